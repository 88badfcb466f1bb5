//! The Python package: `python/tests` (pytest) run against this build's `vsi`, in a virtual
//! environment under the target folder that this test makes (and `.ci/run` makes first) with
//! the pinned `python/requirements-test.txt`. The package is built by maturin with the dev
//! profile into the same target folder, so the libraries it shares with the CLI are not built
//! twice. Without Python 3 or PyPI it says so and passes; a package that does not build or a
//! Python test that fails fails this test.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The virtual environment's folder.
fn venv() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("the target folder")
        .join("python-venv")
}

fn run(cmd: &mut Command) -> Option<String> {
    let out = cmd.output().ok()?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out.status.success().then_some(text)
}

/// The environment's Python, with maturin, numpy and pytest; `None` (said) where it cannot
/// be made here.
fn python(repo: &Path) -> Option<PathBuf> {
    let dir = venv();
    let py = dir.join("bin").join("python");
    if !py.is_file() {
        let made = run(Command::new("python3").arg("-m").arg("venv").arg(&dir));
        if made.is_none() {
            eprintln!("note: no python3 with venv here; the Python package is not tested");
            return None;
        }
    }
    let ready = run(Command::new(&py).args(["-c", "import maturin, numpy, pytest"])).is_some();
    if !ready {
        let req = repo.join("python").join("requirements-test.txt");
        let installed = run(Command::new(&py)
            .args(["-m", "pip", "install", "-q", "-r"])
            .arg(&req));
        if installed.is_none() {
            eprintln!(
                "note: could not install {} (no PyPI?); the Python package is not tested",
                req.display()
            );
            return None;
        }
    }
    Some(py)
}

#[test]
fn the_python_package_builds_and_its_tests_pass() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let Some(py) = python(repo) else {
        return;
    };
    let bin = py.parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let target = venv().parent().unwrap().to_path_buf();
    let build = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--no-build-isolation",
            "--no-deps",
            "--force-reinstall",
        ])
        .arg(repo.join("python"))
        .env("PATH", &path)
        .env("CARGO_TARGET_DIR", &target)
        .env("MATURIN_PEP517_ARGS", "--profile dev")
        .output()
        .unwrap();
    assert!(
        build.status.success(),
        "pip install ./python failed:\n{}{}",
        String::from_utf8_lossy(&build.stdout),
        String::from_utf8_lossy(&build.stderr)
    );
    let tests = Command::new(&py)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(repo.join("python").join("tests"))
        .env("VSI_BIN", assert_cmd::cargo::cargo_bin("vsi"))
        .current_dir(repo)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&tests.stdout),
        String::from_utf8_lossy(&tests.stderr)
    );
    eprintln!("{said}");
    assert!(tests.status.success(), "pytest failed:\n{said}");
    assert!(
        !said.contains("skipped"),
        "a comparison with the CLI was skipped:\n{said}"
    );
}
