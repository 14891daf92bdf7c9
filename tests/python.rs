//! The Python bindings' tests (python/tests, pytest) as part of `cargo test
//! --release`: a venv under the target folder with maturin, numpy and
//! pytest from PyPI, the module built into it by `maturin develop` with the
//! workspace's `python-test` profile (see Cargo.toml), then pytest against
//! this build's `trident`.
//!
//! With `CI` set, a machine without python3 or its venv module fails the
//! test; elsewhere it is skipped with the reason printed.

#![cfg(feature = "cli")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// What the venv needs; a change here reinstalls.
const PACKAGES: &[&str] = &["maturin>=1.7,<2", "numpy", "pytest"];

fn run(what: &str, cmd: &mut Command) -> Result<Output, String> {
    let out = cmd.output().map_err(|e| format!("{what}: cannot start: {e}"))?;
    if out.status.success() {
        Ok(out)
    } else {
        Err(format!(
            "{what}: {}\n--- stdout\n{}\n--- stderr\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

/// A venv with `PACKAGES`, made once and kept in the target folder.
fn venv(python: &str, dir: &Path) -> Result<PathBuf, String> {
    let marker = dir.join("trident-packages.txt");
    let wanted = PACKAGES.join("\n");
    let bin = dir.join("bin");
    if std::fs::read_to_string(&marker).ok().as_deref() == Some(wanted.as_str()) && bin.join("python").exists() {
        return Ok(bin);
    }
    run("python3 -m venv", Command::new(python).args(["-m", "venv", "--clear"]).arg(dir))?;
    run(
        "pip install",
        Command::new(bin.join("python"))
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
            .args(PACKAGES),
    )?;
    std::fs::write(&marker, wanted).map_err(|e| format!("{}: {e}", marker.display()))?;
    Ok(bin)
}

#[test]
fn python_bindings() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty());
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let has_venv =
        Command::new(&python).args(["-c", "import venv, ensurepip"]).output().is_ok_and(|o| o.status.success());
    if !has_venv {
        let why = format!("{python} with its venv and ensurepip modules is not installed");
        assert!(!ci, "{why}; CI needs it for the Python bindings' tests");
        eprintln!("skipped: {why}");
        return;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
    let bin = match venv(&python, &dir) {
        Ok(bin) => bin,
        // Without PyPI (offline) there is nothing to test with.
        Err(e) if !ci => {
            eprintln!("skipped: the venv could not be made: {e}");
            return;
        }
        Err(e) => panic!("{e}"),
    };
    let path = std::env::join_paths(
        std::iter::once(bin.clone()).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .expect("PATH joins");
    let in_venv = |program: &str| {
        let mut c = Command::new(bin.join(program));
        c.current_dir(repo).env("VIRTUAL_ENV", &dir).env("PATH", &path).env("PYTHONDONTWRITEBYTECODE", "1");
        c
    };
    if let Err(e) = run(
        "maturin develop",
        in_venv("maturin")
            .args(["develop", "--profile", "python-test", "--quiet", "-m"])
            .arg(repo.join("python/Cargo.toml")),
    ) {
        panic!("{e}");
    }
    let tests = in_venv("python")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "python/tests"])
        .env("TRIDENT_BIN", env!("CARGO_BIN_EXE_trident"))
        .output()
        .expect("pytest starts");
    let stdout = String::from_utf8_lossy(&tests.stdout);
    print!("{stdout}");
    assert!(
        tests.status.success(),
        "pytest failed ({}):\n{stdout}\n{}",
        tests.status,
        String::from_utf8_lossy(&tests.stderr)
    );
}
