// The clinic page of `vsi serve`: every control becomes a field of a request to the JSON API
// (docs/serve.md). While a slider moves, small previews are asked for, each one cancelling
// the one before; when it is let go, the full-size picture.
"use strict";

const $ = (sel, root = document) => root.querySelector(sel);
const RETRY_MS = 400; // wait before asking again when the server is busy (503)
const RETRIES = 20;

let catalog = null;
const photo = { image: null, depth: null };
let inflight = null; // the AbortController of the render in flight
let renderCount = 0;

function status(text, isError = false) {
  const el = $("#status");
  el.textContent = text;
  el.classList.toggle("error", isError);
}

async function api(path, body, signal) {
  const r = await fetch(path, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify(body),
    signal,
  });
  let j = null;
  try { j = await r.json(); } catch (_) { j = { error: `HTTP ${r.status}` }; }
  return { ok: r.ok, status: r.status, json: j };
}

// ---- the sides (eye A, and eye B when comparing) ----

function makeSide(index) {
  const root = $("#side-template").content.firstElementChild.cloneNode(true);
  root.id = `side-${"ab"[index]}`;
  $(".side-name", root).textContent = index === 0 ? "Eye A" : "Eye B";
  $("#sides").appendChild(root);
  const side = { index, root, measuredPupil: 6 };
  const eye = $(".eye", root);
  for (const p of catalog.presets) {
    const o = new Option(p.name, p.name);
    o.title = p.description;
    eye.add(o);
  }
  eye.value = index === 0 ? "keratoconus" : "normal";
  if (![...eye.options].some((o) => o.value === eye.value)) eye.selectedIndex = 0;
  eyeChanged(side);
  eye.addEventListener("change", () => { eyeChanged(side); settled(side); });
  for (const cls of ["pupil", "fixate", "age"]) {
    const input = $(`.${cls}`, root);
    input.addEventListener("input", () => { showValues(side); dragging(); });
    input.addEventListener("change", () => settled(side));
  }
  $(".correct", root).addEventListener("change", () => {
    $(".rx-row", root).hidden = $(".correct", root).value !== "rx";
    settled(side);
  });
  $(".rx", root).addEventListener("change", () => settled(side));
  $(".label", root).addEventListener("change", () => settled(side));
  $(".glare", root).addEventListener("change", () => settled(side));
  $(".eye-file", root).addEventListener("change", (e) => uploadEye(side, e.target, "eye"));
  $(".slopes-file", root).addEventListener("change", (e) => uploadEye(side, e.target, "slopes"));
  showValues(side);
  return side;
}

function eyeChanged(side) {
  const name = $(".eye", side.root).value;
  const preset = catalog.presets.find((p) => p.name === name);
  const opt = $(".eye", side.root).selectedOptions[0];
  side.measuredPupil = preset ? preset.pupil_mm : Number(opt.dataset.pupil || 6);
  $(".about", side.root).textContent = preset ? preset.description : opt.title;
  const pupil = $(".pupil", side.root);
  pupil.max = side.measuredPupil;
  pupil.min = Math.min(2, side.measuredPupil);
  pupil.value = side.measuredPupil;
  showValues(side);
}

function fixateText(d) {
  return d <= 0 ? "far away" : `${(1 / d).toFixed(2)} m (${d.toFixed(2)} D)`;
}

function showValues(side) {
  const r = side.root;
  $(".pupil-out", r).textContent = `${Number($(".pupil", r).value).toFixed(1)} mm`;
  $(".fixate-out", r).textContent = fixateText(Number($(".fixate", r).value));
  $(".age-out", r).textContent = `${$(".age", r).value} years`;
}

function sideRequest(side) {
  const r = side.root;
  const d = Number($(".fixate", r).value);
  const req = {
    eye: $(".eye", r).value,
    pupil_mm: Number($(".pupil", r).value),
    fixate_m: d <= 0 ? "inf" : Number((1 / d).toFixed(4)),
    age: Number($(".age", r).value),
    correct: $(".correct", r).value,
  };
  if (req.correct === "rx") req.rx = $(".rx", r).value.trim();
  const label = $(".label", r).value.trim();
  if (label) req.label = label;
  if ($(".glare", r).checked) { req.straylight = "cie"; req.starburst = true; }
  return req;
}

async function uploadEye(side, input, kind) {
  const file = input.files[0];
  if (!file) return;
  const q = new URLSearchParams({ kind, name: file.name });
  const pupil = $(".upload-pupil", side.root).value;
  const nm = $(".upload-wavelength", side.root).value;
  if (pupil) q.set("pupil_mm", pupil);
  if (nm) q.set("wavelength_nm", nm);
  status(`Reading ${file.name}...`);
  const r = await fetch(`/api/upload?${q}`, { method: "POST", body: file });
  const j = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  input.value = "";
  if (!r.ok) { status(j.error, true); return; }
  for (const s of sides) {
    const o = new Option(`${j.eye} (uploaded ${j.name})`, j.id);
    o.dataset.pupil = j.pupil_mm;
    o.title = `uploaded from ${j.name}: ${j.pupil_mm} mm pupil, ${j.wavelength_nm} nm`;
    $(".eye", s.root).add(o);
  }
  $(".eye", side.root).value = j.id;
  eyeChanged(side);
  settled(side);
}

// ---- the scene ----

function sceneRequest() {
  const v = $("#scene").value;
  if (v === "chart") {
    return { kind: "chart", chart: $("#chart-kind").value, distance_m: Number($("#chart-distance").value) };
  }
  if (v === "photo") {
    const s = { kind: "photo", image: photo.image, fov_deg: Number($("#photo-fov").value) };
    const m = $("#photo-distance").value;
    if (photo.depth && !m) {
      s.depth = photo.depth;
      s.depth_unit = $("#photo-depth-unit").value;
      if ($("#photo-fill-holes").checked) s.fill_holes = true;
    } else {
      s.distance_m = Number(m || 2);
    }
    return s;
  }
  return { kind: "scene", name: v };
}

function request(preview) {
  const req = { scene: sceneRequest(), sides: [sideRequest(sides[0])], preview };
  if ($("#compare").checked) req.sides.push(sideRequest(sides[1]));
  if (req.scene.kind === "scene" && req.scene.name === "night-street") {
    // The night street's road is about 1 cd/m2: lifted 6 stops under a filmic curve, as the
    // eye adapted to the street sees it, with the lamps far above white.
    req.tonemap = "filmic";
    req.exposure = 6;
  }
  return req;
}

async function uploadPhoto(input, kind) {
  const file = input.files[0];
  if (!file) return;
  status(`Reading ${file.name}...`);
  const r = await fetch(`/api/upload?${new URLSearchParams({ kind, name: file.name })}`, { method: "POST", body: file });
  const j = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) { status(j.error, true); input.value = ""; return; }
  photo[kind] = j.id;
  render(false);
}

// ---- rendering ----

// While a slider moves, at most one preview is in flight; the newest settings wait for it
// (replacing any older ones waiting, which so are never sent) and go when it ends.
let previewBusy = false;
let previewWaiting = false;

function dragging() {
  if (previewBusy) { previewWaiting = true; return; }
  previewBusy = true;
  render(true).finally(() => {
    previewBusy = false;
    if (previewWaiting) { previewWaiting = false; dragging(); }
  });
}

function settled(side) {
  previewWaiting = false;
  render(false);
  if (side) numbers(side);
}

// Renders the page's settings: a preview, or the full-size picture, which cancels any render
// in flight (the server stops a cancelled render between its depth planes).
async function render(preview, attempt = 0) {
  if ($("#scene").value === "photo" && !photo.image) { status("Choose a photo (and its depth map) first."); return; }
  if (!preview && inflight) inflight.abort();
  if (preview && inflight && !inflight.preview) return; // a full-size picture is on its way
  const ctl = new AbortController();
  ctl.preview = preview;
  inflight = ctl;
  status(preview ? "Preview..." : "Rendering...");
  const req = request(preview);
  let res;
  try {
    res = await api("/api/render", req, ctl.signal);
  } catch (e) {
    if (e.name !== "AbortError") status(`The server did not answer: ${e.message}`, true);
    return;
  }
  if (ctl !== inflight) return;
  if (!res.ok) {
    inflight = null;
    if (res.status === 503 && !preview && attempt < RETRIES) {
      await new Promise((ok) => setTimeout(ok, RETRY_MS));
      if (inflight === null) render(false, attempt + 1);
    } else if (res.status !== 503) {
      status(res.json.error, true);
      if (!preview) staleResult();
    }
    return;
  }
  const j = res.json;
  const img = $("#picture");
  await new Promise((ok) => { img.onload = ok; img.onerror = ok; img.src = j.png; });
  if (ctl !== inflight) return;
  inflight = null;
  renderCount += 1;
  img.dataset.renders = String(renderCount);
  img.dataset.result = j.id;
  img.classList.toggle("preview", j.preview);
  img.classList.remove("stale");
  if (!j.preview) {
    for (const [id, url] of [["#download-png", j.png], ["#download-exr", j.exr], ["#download-settings", j.settings]]) {
      $(id).href = url;
      $(id).classList.remove("disabled");
    }
  }
  const flat = req.scene.kind === "photo" && req.scene.distance_m !== undefined && !$("#photo-distance").value;
  const who = j.sides.map((s) => `${s.label}: ${s.pupil_mm.toFixed(1)} mm pupil, ${s.planes} depth plane${s.planes === 1 ? "" : "s"}${s.correction ? ", " + s.correction : ""}`);
  const note = flat ? ` No depth map: the photo is taken as flat at ${req.scene.distance_m} m.` : "";
  status(`${j.preview ? "Preview" : "Picture"} ${j.width} x ${j.height} in ${j.seconds.toFixed(2)} s. ${who.join("; ")}.${note}`);
}

// After a refused render the picture on screen no longer matches the settings: it is dimmed
// and its downloads withdrawn, so that nobody takes it for what the settings give.
function staleResult() {
  const img = $("#picture");
  img.classList.add("stale");
  delete img.dataset.result;
  for (const id of ["#download-png", "#download-exr", "#download-settings"]) {
    $(id).removeAttribute("href");
    $(id).classList.add("disabled");
  }
}

function fmt(v, digits = 2) {
  return (v >= 0 ? "+" : "") + v.toFixed(digits);
}

// Fills `box` with a heading and either a table of [name, value] rows or a line of text;
// text only, never HTML, since eye names come from uploaded files.
function fillBox(box, title, rows, text, isError = false) {
  box.replaceChildren();
  const h = document.createElement("h3");
  h.textContent = title;
  box.appendChild(h);
  if (rows) {
    const t = document.createElement("table");
    for (const [k, v] of rows) {
      const tr = t.insertRow();
      tr.insertCell().textContent = k;
      tr.insertCell().textContent = v;
    }
    box.appendChild(t);
  } else {
    const p = document.createElement("p");
    p.textContent = text;
    if (isError) p.className = "error";
    box.appendChild(p);
  }
}

async function numbers(side) {
  let box = document.getElementById(`numbers-${side.index}`);
  if (!box) {
    box = document.createElement("div");
    box.className = "numbers";
    box.id = `numbers-${side.index}`;
    $("#numbers").appendChild(box);
  }
  const title = side.index === 0 ? "Eye A" : "Eye B";
  box.hidden = side.index === 1 && !$("#compare").checked;
  fillBox(box, title, null, "Working out the numbers...");
  const res = await api("/api/eye", sideRequest(side));
  if (!res.ok) {
    if (res.status === 503) { setTimeout(() => numbers(side), RETRY_MS); return; }
    fillBox(box, title, null, res.json.error, true);
    return;
  }
  const n = res.json;
  const rx = n.refraction_at_555nm;
  const a = n.acuity;
  fillBox(box, title, [
    ["Eye", `${n.eye}${n.side ? " " + n.side : ""}`],
    ["Refraction (555 nm)", `${fmt(rx.sphere_D)} ${fmt(rx.cylinder_D)} x ${Math.round(rx.axis_deg)}`],
    [`RMS over ${n.pupil_mm.toFixed(1)} mm`, `${n.rms_um.toFixed(3)} um (higher orders ${n.rms_higher_order_um.toFixed(3)} um)`],
    ["Predicted acuity", `logMAR ${a.logMAR.toFixed(2)} (${a.snellen}), ${n.correction === "none" ? "uncorrected" : "with " + n.correction}`],
  ]);
}

async function report() {
  const body = { sides: [sideRequest(sides[0])] };
  if ($("#compare").checked) body.sides.push(sideRequest(sides[1]));
  status("Writing the report (about 20 s per eye)...");
  if (await postAndSave("/api/report", body, "vsi-report.html")) status("Report written.");
}

// POSTs `body` to `url` and hands the answer to the browser as a download named `name`;
// false (with the error shown) when the server refuses.
async function postAndSave(url, body, name) {
  const r = await fetch(url, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) });
  if (!r.ok) { const j = await r.json().catch(() => ({ error: `HTTP ${r.status}` })); status(j.error, true); return false; }
  const link = document.createElement("a");
  link.href = URL.createObjectURL(await r.blob());
  link.download = name;
  document.body.appendChild(link);
  link.click();
  link.remove();
  return true;
}

// The pupil an opening-pupil animation starts from (mm): a bright-light pupil.
const ANIMATION_START_PUPIL_MM = 2;

async function animation() {
  const kind = $("#animation").value;
  const a = sideRequest(sides[0]);
  const body = { scene: sceneRequest(), sides: [a], animation: kind };
  const base = request(false);
  if (base.tonemap) { body.tonemap = base.tonemap; body.exposure = base.exposure; }
  if (kind === "pupil") {
    body.from = Math.min(ANIMATION_START_PUPIL_MM, a.pupil_mm);
    body.to = a.pupil_mm;
  } else if (kind === "focus-pull") {
    body.from = "inf";
    body.to = a.fixate_m;
    if (a.fixate_m === "inf") { status("Set where the eye looks (a near distance) for the gaze to move to.", true); return; }
  } else {
    if (!$("#compare").checked) { status("Show a second eye side by side: it is the eye the first becomes.", true); return; }
    body.sides.push(sideRequest(sides[1]));
  }
  status("Making the animation (a few seconds per second of clip)...");
  if (await postAndSave("/api/animate", body, "vsi-animation.mp4")) status("Animation made.");
}

let sides = [];

async function start() {
  const r = await fetch("/api/catalog");
  catalog = await r.json();
  const scene = $("#scene");
  scene.add(new Option("an eye chart", "chart"));
  for (const s of catalog.scenes) scene.add(new Option(`scene: ${s}`, s));
  scene.add(new Option("your photo with its depth", "photo"));
  for (const c of catalog.charts) $("#chart-kind").add(new Option(c, c));
  sides = [makeSide(0), makeSide(1)];
  sides[1].root.hidden = true;
  scene.addEventListener("change", () => {
    $("#chart-options").hidden = scene.value !== "chart";
    $("#photo-options").hidden = scene.value !== "photo";
    render(false);
  });
  for (const id of ["#chart-kind", "#chart-distance", "#photo-distance", "#photo-fov", "#photo-depth-unit", "#photo-fill-holes"]) {
    $(id).addEventListener("change", () => render(false));
  }
  $("#photo-image").addEventListener("change", (e) => uploadPhoto(e.target, "image"));
  $("#photo-depth").addEventListener("change", (e) => uploadPhoto(e.target, "depth"));
  $("#compare").addEventListener("change", () => {
    sides[1].root.hidden = !$("#compare").checked;
    render(false);
    if ($("#compare").checked) numbers(sides[1]);
    else { const b = document.getElementById("numbers-1"); if (b) b.hidden = true; }
  });
  $("#make-report").addEventListener("click", report);
  $("#make-animation").addEventListener("click", animation);
  render(false);
  numbers(sides[0]);
}

start().catch((e) => status(`Cannot start: ${e.message}`, true));
