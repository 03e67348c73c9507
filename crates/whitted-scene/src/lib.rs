//! # whitted-scene
//!
//! Reads scene files and builds [`whitted_core::Scene`]s. The native format is TOML (documented in
//! `docs/scene-format.md`); meshes come from Wavefront OBJ files named relative to the scene.
//! Every error carries the file, line and column it is about ([`LoadError`]).
//!
//! *Invariant:* this is the only crate of whitted that reads files.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod build;
pub mod desc;
pub mod error;
pub mod image;
pub mod memory;
pub mod mit6837;
pub mod mtl;
pub mod obj;
pub mod ply;

pub use build::{LoadedScene, DEFAULT_MATERIAL};
pub use error::{LoadError, Location};

use std::path::Path;

/// Largest scene file read, so that pointing whitted at a huge file fails fast and clearly.
pub const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;

/// Loads the scene file at `path`: a course scene (`.txt`, [`mit6837`]) or a native TOML scene.
pub fn load_file(path: &Path) -> Result<LoadedScene, LoadError> {
    let is_course = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("txt"));
    if is_course {
        return mit6837::load_file(path);
    }
    let src = read_text(path, "a scene file (.toml)")?;
    load_str(&src, path)
}

/// The text of the file at `path` (`what` says what kind of file was expected, for errors).
pub(crate) fn read_text(path: &Path, what: &str) -> Result<String, LoadError> {
    let meta = std::fs::metadata(path)
        .map_err(|e| LoadError::file(path, format!("cannot read the file: {e}")))?;
    if meta.is_dir() {
        return Err(LoadError::file(
            path,
            format!("is a directory; expected {what}"),
        ));
    }
    if meta.len() > MAX_SCENE_FILE_BYTES {
        return Err(LoadError::file(
            path,
            format!(
                "the file is {} bytes; expected at most {MAX_SCENE_FILE_BYTES}",
                meta.len()
            ),
        ));
    }
    let bytes = std::fs::read(path)
        .map_err(|e| LoadError::file(path, format!("cannot read the file: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
        LoadError::at(path, &text, at..at + 1, "the file is not valid UTF-8 text")
    })
}

/// Loads a scene from its text `src`; `path` names it in errors and anchors relative mesh paths.
pub fn load_str(src: &str, path: &Path) -> Result<LoadedScene, LoadError> {
    let desc: desc::SceneDesc = toml::from_str(src).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        LoadError::at(path, src, span, e.message().trim_end().to_string())
    })?;
    build::build(path, src, &desc)
}
