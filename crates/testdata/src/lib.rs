//! Locates the shared real data (`../shared/data` beside the project root) for tests.
//!
//! Tests on real data call [`data_dir`] (or the [`require_data!`] macro). When the folder is
//! absent (a newcomer's clone) the test prints a notice and returns early; when the
//! environment variable `OSM_ALC_REQUIRE_DATA=1` is set (as `.ci/run` does), a missing folder
//! or file fails the test instead.

use std::path::{Path, PathBuf};

/// The environment variable that turns a skip into a failure.
pub const REQUIRE_VAR: &str = "OSM_ALC_REQUIRE_DATA";
/// Optional override of the data folder.
pub const DATA_VAR: &str = "OSM_ALC_DATA";

/// Whether missing data must fail the test.
pub fn required() -> bool {
    std::env::var(REQUIRE_VAR)
        .map(|v| v == "1")
        .unwrap_or(false)
}

/// The workspace root (two levels above this crate's manifest).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The shared data folder if it exists. Otherwise prints a skip notice naming `what` and
/// returns `None`, or panics when [`required`] is set.
pub fn data_dir(what: &str) -> Option<PathBuf> {
    let dir = std::env::var_os(DATA_VAR)
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("..").join("shared").join("data"));
    if dir.is_dir() {
        return Some(dir);
    }
    missing(what, &dir)
}

/// A file under the shared data folder (`rel` like `"osm/West-Oakland.osm.bz2"`), with the
/// same skip-or-fail rule when the folder or the file is absent.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let dir = data_dir(rel)?;
    let path = dir.join(rel);
    if path.exists() {
        Some(path)
    } else {
        missing(rel, &path)
    }
}

fn missing(what: &str, path: &Path) -> Option<PathBuf> {
    if required() {
        panic!(
            "{REQUIRE_VAR}=1 but the shared data for `{what}` is missing at {}",
            path.display()
        );
    }
    eprintln!(
        "SKIPPED (no shared data): `{what}` needs {}; set {REQUIRE_VAR}=1 to make this a failure",
        path.display()
    );
    None
}

/// `let path = require_data!("osm/x.osm");` returns from the test early when the file is
/// absent and not required.
#[macro_export]
macro_rules! require_data {
    ($rel:expr) => {
        match $crate::data_file($rel) {
            Some(p) => p,
            None => return,
        }
    };
}

/// The Python interpreter named by `$OSM_ALC_PYTHON` if it can `import` every module of
/// `modules` (e.g. `"mcap, mcap_ros2, rosbags"`); `packages` names them for the notice.
/// Without it the test prints SKIPPED and gets `None`, or fails when [`required`] is set
/// (`.ci/run` provides the interpreter from its pinned venv).
pub fn python_with(modules: &str, packages: &str) -> Option<String> {
    let py = std::env::var("OSM_ALC_PYTHON").ok();
    let ok = py.as_ref().is_some_and(|p| {
        std::process::Command::new(p)
            .args(["-c", &format!("import {modules}")])
            .status()
            .is_ok_and(|s| s.success())
    });
    if ok {
        return py;
    }
    assert!(
        !required(),
        "{REQUIRE_VAR}=1 but $OSM_ALC_PYTHON ({py:?}) lacks {packages}"
    );
    println!("SKIPPED: $OSM_ALC_PYTHON with {packages} not available");
    None
}
