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
pub mod mtl;
pub mod obj;
pub mod ply;

pub use build::{LoadedScene, DEFAULT_MATERIAL};
pub use error::{LoadError, Location};

use std::path::Path;

/// Largest scene file read, so that pointing whitted at a huge file fails fast and clearly.
pub const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;

/// Loads the scene file at `path`.
pub fn load_file(path: &Path) -> Result<LoadedScene, LoadError> {
    let meta = std::fs::metadata(path)
        .map_err(|e| LoadError::file(path, format!("cannot read the scene file: {e}")))?;
    if meta.is_dir() {
        return Err(LoadError::file(
            path,
            "is a directory; expected a scene file (.toml)",
        ));
    }
    if meta.len() > MAX_SCENE_FILE_BYTES {
        return Err(LoadError::file(
            path,
            format!(
                "the scene file is {} bytes; expected at most {MAX_SCENE_FILE_BYTES}",
                meta.len()
            ),
        ));
    }
    let bytes = std::fs::read(path)
        .map_err(|e| LoadError::file(path, format!("cannot read the scene file: {e}")))?;
    let src = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
        LoadError::at(
            path,
            &text,
            at..at + 1,
            "the scene file is not valid UTF-8 text",
        )
    })?;
    load_str(&src, path)
}

/// Loads a scene from its text `src`; `path` names it in errors and anchors relative mesh paths.
pub fn load_str(src: &str, path: &Path) -> Result<LoadedScene, LoadError> {
    let desc: desc::SceneDesc = toml::from_str(src).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        LoadError::at(path, src, span, e.message().trim_end().to_string())
    })?;
    build::build(path, src, &desc)
}
