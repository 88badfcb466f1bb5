//! `vsi serve` end to end: the API renders uploads to the pixels `vsi render` makes, refuses
//! bad uploads with 4xx and keeps serving, turns a burst away with 503 without hanging, and
//! the page works in headless Chromium driven by Playwright.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::{json, Value};

fn vsi() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("vsi").unwrap()
}

/// A running `vsi serve` on a free port, stopped when dropped.
struct Server {
    child: Child,
    port: u16,
    url: String,
}

impl Server {
    fn start(extra: &[&str]) -> Server {
        let bin = assert_cmd::cargo::cargo_bin("vsi");
        let mut child = Command::new(bin)
            .args(["serve", "--port", "0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut out = child.stdout.take().unwrap();
        // The first line says where it listens: "vsi serve: http://127.0.0.1:PORT/ ...".
        let mut line = Vec::new();
        let mut byte = [0u8; 1];
        while out.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
            line.push(byte[0]);
        }
        let line = String::from_utf8(line).unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| panic!("no address in {line:?}"))
            .to_string();
        let port = url
            .trim_end_matches('/')
            .rsplit(':')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        Server { child, port, url }
    }

    /// One HTTP/1.1 exchange: (status, body).
    fn call(&self, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(300))).unwrap();
        let head = format!(
            "{method} {path} HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
            body.len()
        );
        s.write_all(head.as_bytes()).unwrap();
        s.write_all(body).unwrap();
        read_response(&mut s)
    }

    fn json(&self, method: &str, path: &str, body: &Value) -> (u16, Value) {
        let (status, bytes) = self.call(method, path, body.to_string().as_bytes());
        let v = serde_json::from_slice(&bytes)
            .unwrap_or_else(|_| panic!("{path}: not JSON: {}", String::from_utf8_lossy(&bytes)));
        (status, v)
    }

    fn upload(&self, query: &str, bytes: &[u8]) -> (u16, Value) {
        let (status, body) = self.call("POST", &format!("/api/upload?{query}"), bytes);
        (status, serde_json::from_slice(&body).unwrap())
    }

    /// The server still answers.
    fn alive(&self) {
        let (status, v) = self.json("GET", "/api/catalog", &json!({}));
        assert_eq!(status, 200);
        assert!(v["presets"].as_array().unwrap().len() > 3);
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Reads one response (Content-Length or chunked): (status, body). It stops at the end of
/// the body, not of the connection, which a server may keep open after refusing a body.
fn read_response(s: &mut TcpStream) -> (u16, Vec<u8>) {
    let mut raw = Vec::new();
    let mut buf = [0u8; 65536];
    let (split, head) = loop {
        let n = s.read(&mut buf).unwrap();
        assert!(n > 0, "the connection closed before a header");
        raw.extend_from_slice(&buf[..n]);
        if let Some(i) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            break (i, String::from_utf8_lossy(&raw[..i]).to_ascii_lowercase());
        }
    };
    let status: u16 = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(
        status >= 200,
        "an interim {status} answer: the body was asked for"
    );
    let length: Option<usize> = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .map(|v| v.trim().parse().unwrap());
    let chunked = head.contains("transfer-encoding: chunked");
    loop {
        let body = &raw[split + 4..];
        let complete = match length {
            Some(n) => body.len() >= n,
            None if chunked => body.ends_with(b"0\r\n\r\n"),
            None => false,
        };
        if complete {
            break;
        }
        let n = s.read(&mut buf).unwrap();
        if n == 0 {
            break;
        }
        raw.extend_from_slice(&buf[..n]);
    }
    let mut body = raw[split + 4..].to_vec();
    if chunked {
        let mut out = Vec::new();
        let mut rest = &body[..];
        loop {
            let nl = rest.windows(2).position(|w| w == b"\r\n").unwrap();
            let n = usize::from_str_radix(std::str::from_utf8(&rest[..nl]).unwrap().trim(), 16)
                .unwrap();
            if n == 0 {
                break;
            }
            out.extend_from_slice(&rest[nl + 2..nl + 2 + n]);
            rest = &rest[nl + 4 + n..];
        }
        body = out;
    }
    (status, body)
}

fn rgb8(bytes: &[u8]) -> image::RgbImage {
    image::load_from_memory(bytes).unwrap().to_rgb8()
}

fn rgb32f(path: &Path) -> image::Rgb32FImage {
    image::open(path).unwrap().to_rgb32f()
}

/// A photo with depth that none of the server's code drew: the occluding-bar scene written
/// by `vsi scene` as a PNG with its EXR depth.
fn photo(dir: &Path) -> (PathBuf, PathBuf) {
    let png = dir.join("photo.png");
    vsi()
        .args(["scene", "scenes/occluding-bar.toml", "-o"])
        .arg(&png)
        .arg("--quiet")
        .assert()
        .success();
    (png, dir.join("photo-depth.exr"))
}

#[test]
fn an_uploaded_eye_and_photo_render_to_the_pixels_of_vsi_render() {
    let dir = tempfile::tempdir().unwrap();
    let (png, depth) = photo(dir.path());
    let eye = dir.path().join("eye.json");
    vsi()
        .args(["eye", "rescale", "keratoconus", "--pupil-mm", "4.5", "-o"])
        .arg(&eye)
        .assert()
        .success();
    let server = Server::start(&[]);
    let (s, e) = server.upload("kind=eye&name=eye.json", &std::fs::read(&eye).unwrap());
    assert_eq!(s, 200, "{e}");
    assert_eq!(e["pupil_mm"], 4.5);
    let (s, i) = server.upload("kind=image&name=photo.png", &std::fs::read(&png).unwrap());
    assert_eq!(s, 200, "{i}");
    let (s, d) = server.upload(
        "kind=depth&name=photo-depth.exr",
        &std::fs::read(&depth).unwrap(),
    );
    assert_eq!(s, 200, "{d}");
    let request = json!({
        "scene": {"kind": "photo", "image": i["id"], "depth": d["id"]},
        "sides": [{"eye": e["id"], "pupil_mm": 3.5, "fixate_m": 1.5, "age": 45, "correct": "sphcyl"}]
    });
    let (s, r) = server.json("POST", "/api/render", &request);
    assert_eq!(s, 200, "{r}");
    let (s, got_png) = server.call("GET", r["png"].as_str().unwrap(), b"");
    assert_eq!(s, 200);
    let (s, got_exr) = server.call("GET", r["exr"].as_str().unwrap(), b"");
    assert_eq!(s, 200);
    let (_, settings) = server.json("GET", r["settings"].as_str().unwrap(), &json!({}));

    // The command the settings give, run by the CLI on the same files, makes the same picture.
    let command = settings["sides"][0]["command"][0].as_str().unwrap();
    assert_eq!(
        command,
        "vsi render eye.json --image photo.png --depth photo-depth.exr --pupil-mm 3.5 --fixate-m 1.5 --age 45 --correct sphcyl -o picture.png"
    );
    let words: Vec<&str> = command.split_whitespace().collect();
    assert_eq!(words[0], "vsi");
    for out in ["picture.png", "picture.exr"] {
        let mut args: Vec<String> = words[1..words.len() - 1]
            .iter()
            .map(|w| w.to_string())
            .collect();
        args.push(out.into());
        vsi()
            .current_dir(dir.path())
            .args(&args)
            .arg("--quiet")
            .assert()
            .success();
    }
    let cli_png = std::fs::read(dir.path().join("picture.png")).unwrap();
    assert_eq!(rgb8(&got_png), rgb8(&cli_png), "the PNG's pixels");
    std::fs::write(dir.path().join("served.exr"), &got_exr).unwrap();
    let (a, b) = (
        rgb32f(&dir.path().join("served.exr")),
        rgb32f(&dir.path().join("picture.exr")),
    );
    assert_eq!(a.dimensions(), b.dimensions());
    assert!(a.as_raw() == b.as_raw(), "the EXR's linear values");
    // The settings are the sidecar vsi render writes, under the user's file names.
    let side = &settings["sides"][0]["settings"];
    let sidecar: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("picture.json")).unwrap()).unwrap();
    assert_eq!(side["image"], "photo.png");
    for key in ["width", "height", "arcmin_per_px", "luminance_cd_m2"] {
        assert_eq!(side[key], sidecar[key], "{key}");
    }
    for key in [
        "pupil_mm",
        "accommodation_d",
        "planes_d",
        "correction",
        "method",
    ] {
        assert_eq!(
            side["eyes"][0][key], sidecar["eyes"][0][key],
            "eyes[0].{key}"
        );
    }

    // The same request again finds its simulator, with its PSFs, in the cache.
    let made = r["simulators_made"].as_u64().unwrap();
    let (_, again) = server.json("POST", "/api/render", &request);
    assert_eq!(again["simulators_made"].as_u64().unwrap(), made);
    assert_eq!(again["sides"][0]["psfs_computed"], 0, "{again}");
}

/// A small PNG file whose header claims `w x h` pixels: its one data chunk holds almost none.
#[test]
fn an_animation_from_the_page_is_the_clip_vsi_animate_makes() {
    let server = Server::start(&[]);
    let request = json!({
        "scene": {"kind": "chart", "chart": "tumbling-e", "distance_m": 3, "arcmin_per_px": 1.0},
        "sides": [{"eye": "keratoconus", "age": 30}],
        "animation": "pupil", "from": 3, "to": 5, "seconds": 0.5, "fps": 4, "format": "apng"
    });
    let (s, served) = server.call("POST", "/api/animate", request.to_string().as_bytes());
    assert_eq!(s, 200, "{}", String::from_utf8_lossy(&served));
    let dir = tempfile::tempdir().unwrap();
    let chart = dir.path().join("chart.exr");
    vsi()
        .args(["chart", "--kind", "tumbling-e", "--distance-m", "3"])
        .args(["--arcmin-per-px", "1", "--quiet", "-o"])
        .arg(&chart)
        .assert()
        .success();
    let clip = dir.path().join("clip.apng");
    vsi()
        .args([
            "animate",
            "pupil",
            "keratoconus",
            "--from-mm",
            "3",
            "--to-mm",
            "5",
        ])
        .args(["--age", "30", "--fps", "4", "--seconds", "0.5", "--image"])
        .arg(&chart)
        .arg("--depth")
        .arg(dir.path().join("chart-depth.exr"))
        .args(["--quiet", "-o"])
        .arg(&clip)
        .assert()
        .success();
    assert!(
        served == std::fs::read(&clip).unwrap(),
        "the served clip differs from vsi animate's"
    );
    // A morph needs the eye it becomes; a movement nobody knows is refused by name.
    for (bad, says) in [
        (json!({"animation": "morph"}), "two sides"),
        (json!({"animation": "wobble"}), "wobble"),
        (json!({"animation": "pupil", "from": 3}), "from, to"),
        (
            json!({"animation": "pupil", "from": 3, "to": 9}),
            "larger than",
        ),
        (
            json!({"animation": "pupil", "from": 3, "to": 4, "format": "gif"}),
            "gif",
        ),
    ] {
        let mut r = request.clone();
        r.as_object_mut().unwrap().remove("from");
        r.as_object_mut().unwrap().remove("to");
        r.as_object_mut().unwrap().remove("format");
        for (k, v) in bad.as_object().unwrap() {
            r[k] = v.clone();
        }
        let (s, v) = server.json("POST", "/api/animate", &r);
        assert_eq!(s, 400, "{bad}: {v}");
        assert!(v["error"].as_str().unwrap().contains(says), "{bad}: {v}");
    }
    server.alive();
}

#[test]
fn settings_the_page_cannot_honour_are_refused_not_ignored() {
    let server = Server::start(&[]);
    for (path, body, says) in [
        // A report shows both eyes at one pupil: a second pupil was once silently dropped.
        (
            "/api/report",
            json!({"sides": [{"eye": "keratoconus", "pupil_mm": 3}, {"eye": "normal", "pupil_mm": 4}]}),
            "one pupil",
        ),
        // The numbers beside the picture are checked as the render is.
        (
            "/api/eye",
            json!({"eye": "keratoconus", "fixate_m": -2}),
            "fixate",
        ),
        (
            "/api/eye",
            json!({"eye": "normal", "straylight": "banana"}),
            "banana",
        ),
        // Wrong JSON types are bad input: 400, not 422.
        (
            "/api/render",
            json!({"scene": {"kind": "chart"}, "sides": [{"eye": 5}]}),
            "eye",
        ),
    ] {
        let (s, v) = server.json("POST", path, &body);
        assert_eq!(s, 400, "{path} {body}: {v}");
        assert!(
            v["error"].as_str().unwrap().contains(says),
            "{path} {body}: {v}"
        );
    }
    server.alive();
}

fn png_header(w: u32, h: u32) -> Vec<u8> {
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    // An empty zlib stream, then the end.
    let idat = [0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01];
    for (kind, data) in [(&b"IHDR"[..], &ihdr[..]), (b"IDAT", &idat), (b"IEND", &[])] {
        out.extend((data.len() as u32).to_be_bytes());
        let mut chunk = kind.to_vec();
        chunk.extend_from_slice(data);
        out.extend(&chunk);
        out.extend(crc32(&chunk).to_be_bytes());
    }
    out
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn bad_uploads_get_clear_4xx_answers_and_the_server_keeps_serving() {
    let server = Server::start(&[]);
    let cases: [(&str, Vec<u8>, &[&str]); 6] = [
        (
            "kind=image&name=garbage.png",
            b"this is not a picture".to_vec(),
            &["garbage.png"],
        ),
        (
            "kind=image&name=huge.png",
            png_header(30000, 30000),
            &["huge.png", "30000"],
        ),
        (
            "kind=eye&name=nan.toml",
            b"pupil_diameter_mm = 6\nwavelength_nm = 555\nzernike_um = [0.0, nan]\n".to_vec(),
            &["nan.toml", "zernike_um[1]"],
        ),
        (
            "kind=eye&name=eye.exe",
            b"{}".to_vec(),
            &["eye.exe", ".json"],
        ),
        ("kind=picture&name=a.png", b"x".to_vec(), &["picture"]),
        ("kind=depth&name=d.exr", b"not an exr".to_vec(), &["d.exr"]),
    ];
    for (query, body, words) in cases {
        let (status, v) = server.upload(query, &body);
        assert_eq!(status, 400, "{query}: {v}");
        let message = v["error"].as_str().unwrap();
        for w in words {
            assert!(message.contains(w), "{query}: {message:?} lacks {w:?}");
        }
        assert!(
            !message.contains("vsi-serve-"),
            "{query}: names the server's folder: {message}"
        );
        server.alive();
    }
    // A 100 MB body is refused from its Content-Length, before it is sent (as curl sends a
    // large upload, with Expect: 100-continue).
    let mut s = TcpStream::connect(("127.0.0.1", server.port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let head = format!(
        "POST /api/upload?kind=image&name=big.png HTTP/1.1\r\nHost: localhost\r\nContent-Length: {}\r\nExpect: 100-continue\r\nConnection: close\r\n\r\n",
        100 << 20
    );
    s.write_all(head.as_bytes()).unwrap();
    let (status, body) = read_response(&mut s);
    assert_eq!(status, 413, "{}", String::from_utf8_lossy(&body));
    assert!(String::from_utf8_lossy(&body).contains("64 MB"));
    server.alive();
    // Requests that are not what the API takes.
    let bad: [(Value, &[&str]); 6] = [
        (json!({"scene": {"kind": "chart"}, "sides": []}), &["sides"]),
        (
            json!({"scene": {"kind": "chart"}, "sides": [{"eye": "/etc/passwd"}]}),
            &["/etc/passwd", "preset"],
        ),
        (
            json!({"scene": {"kind": "chart"}, "sides": [{"eye": "normal", "pupil_mm": "wide"}]}),
            &["--pupil-mm", "wide"],
        ),
        (
            json!({"scene": {"kind": "photo", "image": "u0-0", "distance_m": 2}, "sides": [{"eye": "normal"}]}),
            &["scene.image", "u0-0"],
        ),
        // The scene's angular size serves both sides: its error names the scene's field.
        (
            json!({"scene": {"kind": "photo", "image": "u0-0", "distance_m": 2, "fov_deg": 0}, "sides": [{"eye": "normal"}]}),
            &["scene.fov_deg 0", "more than 0 and less than 180"],
        ),
        (
            json!({"scene": {"kind": "photo", "image": "u0-0", "distance_m": 2, "arcmin_per_px": -1}, "sides": [{"eye": "normal"}]}),
            &["scene.arcmin_per_px -1", "positive"],
        ),
    ];
    for (req, words) in bad {
        let (status, v) = server.json("POST", "/api/render", &req);
        assert_eq!(status, 400, "{req}: {v}");
        let message = v["error"].as_str().unwrap();
        for w in words {
            assert!(message.contains(w), "{req}: {message:?} lacks {w:?}");
        }
    }
    let (status, bytes) = server.call("POST", "/api/render", b"{not json");
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&bytes));
    let (status, _) = server.call("GET", "/api/results/r999-0/picture.png", b"");
    assert_eq!(status, 404);
    server.alive();
}

#[test]
fn twenty_concurrent_renders_complete_or_get_503_and_none_hangs() {
    let server = std::sync::Arc::new(Server::start(&["--max-renders", "2"]));
    let threads: Vec<_> = (0..20)
        .map(|i| {
            let server = server.clone();
            std::thread::spawn(move || {
                let req = json!({
                    "scene": {"kind": "chart", "distance_m": 6},
                    "sides": [{"eye": "keratoconus", "pupil_mm": 2.0 + 0.1 * i as f64}],
                    "preview": 160
                });
                server.json("POST", "/api/render", &req)
            })
        })
        .collect();
    let answers: Vec<(u16, Value)> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    let done = answers.iter().filter(|a| a.0 == 200).count();
    let busy = answers.iter().filter(|a| a.0 == 503).count();
    assert_eq!(done + busy, 20, "{answers:?}");
    assert!(done >= 2, "{answers:?}");
    for (status, v) in &answers {
        if *status == 503 {
            assert!(
                v["error"].as_str().unwrap().contains("--max-renders"),
                "{v}"
            );
        }
    }
    server.alive();
}

#[test]
fn serve_refuses_bad_flags_and_warns_when_bound_beyond_this_machine() {
    vsi()
        .args(["serve", "--max-renders", "0"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--max-renders: must be 1 to"));
    vsi()
        .args(["serve", "--max-upload-mb", "-3"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--max-upload-mb"));
    let bin = assert_cmd::cargo::cargo_bin("vsi");
    let mut child = Command::new(bin)
        .args(["serve", "--port", "0", "--bind", "0.0.0.0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = child.stderr.take().unwrap();
    let mut line = Vec::new();
    let mut byte = [0u8; 1];
    while err.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
        line.push(byte[0]);
    }
    let _ = child.kill();
    let _ = child.wait();
    let line = String::from_utf8(line).unwrap();
    assert!(line.contains("no authentication"), "{line}");
}

/// The folder of the browser test with Playwright's client installed from its lockfile
/// (`npm ci`, once; `.ci/run` does it first), or `None` without Node, npm or Chromium.
fn playwright() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/e2e");
    let have = |tool: &str| Command::new(tool).arg("--version").output().is_ok();
    if !(have("node") && have("chromium")) {
        return None;
    }
    let installed = || root.join("node_modules/playwright-core").is_dir();
    if !installed() && have("npm") {
        let _ = Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
            .current_dir(&root)
            .status();
    }
    installed().then_some(root)
}

#[test]
fn the_page_works_in_headless_chromium_pick_drag_see_download() {
    let Some(e2e) = playwright() else {
        eprintln!("note: no node, chromium or tests/e2e/node_modules (npm ci --prefix tests/e2e); the page is not driven in a browser");
        return;
    };
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("serve-e2e");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let server = Server::start(&[]);
    let run = Command::new("node")
        .arg(e2e.join("serve.mjs"))
        .arg(&server.url)
        .arg(&out)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{said}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let seen: Value = serde_json::from_str(said.lines().last().unwrap()).unwrap();
    assert_eq!(seen["problems"], json!([]), "{seen}");
    assert_ne!(seen["idBefore"], seen["idAfter"]);
    assert_eq!(
        seen["sawPreview"], true,
        "no preview while dragging: {seen}"
    );
    let downloaded = std::fs::read(out.join("downloaded.png")).unwrap();
    let (w, h) = rgb8(&downloaded).dimensions();
    assert!(
        w > 500 && h > 400,
        "the download is the full-size picture: {w} x {h}"
    );
    let clip = std::fs::read(out.join("animation.mp4")).unwrap();
    assert_eq!(&clip[4..8], b"ftyp", "the animation is an MP4");
    assert!(
        out.join("page.png").is_file(),
        "the screenshot is kept as an artefact"
    );
    eprintln!("screenshot: {}", out.join("page.png").display());
}
