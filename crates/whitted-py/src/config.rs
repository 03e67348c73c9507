//! Render settings from Python: a dict of keyword arguments applied over a scene's own settings.
//!
//! The keys are `RenderConfig`'s field names (`width`, `height`, `max_depth`, `min_weight`,
//! `seed`, `threads`, `tile_size`, `aovs`, `fresnel`, `shadows`), plus `spp`, `sampler` and
//! `filter`, which only take their default values until anti-aliasing lands (issue 4). `None`
//! means "keep the scene's value". This module is the one to change when `RenderConfig` grows.

use crate::error::value_error;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use whitted_core::{Fresnel, RenderConfig, ShadowMode};

/// Names of the output variables, in the order they are reported.
pub(crate) const AOV_NAMES: [&str; 4] = ["depth", "normal", "albedo", "rays"];

/// `base` with the settings of `kwargs` applied, validated.
pub(crate) fn apply(
    base: &RenderConfig,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<RenderConfig> {
    let mut cfg = base.clone();
    let Some(kwargs) = kwargs else {
        cfg.validate().map_err(value_error)?;
        return Ok(cfg);
    };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        if value.is_none() {
            continue;
        }
        match key.as_str() {
            "width" => cfg.width = value.extract()?,
            "height" => cfg.height = value.extract()?,
            "max_depth" => cfg.max_depth = value.extract()?,
            "min_weight" => cfg.min_weight = value.extract()?,
            "seed" => cfg.seed = value.extract()?,
            "threads" => cfg.threads = Some(value.extract()?),
            "tile_size" => cfg.tile_size = value.extract()?,
            "fresnel" => {
                let s: String = value.extract()?;
                cfg.force_fresnel = Some(match s.as_str() {
                    "none" => Fresnel::None,
                    "schlick" => Fresnel::Schlick,
                    "exact" => Fresnel::Exact,
                    _ => {
                        return Err(value_error(format!(
                            "fresnel must be \"none\", \"schlick\" or \"exact\", not {s:?}"
                        )))
                    }
                });
            }
            "shadows" => {
                let s: String = value.extract()?;
                cfg.shadows = match s.as_str() {
                    "opaque" => ShadowMode::Opaque,
                    "tinted" => ShadowMode::Tinted,
                    // No shadow rays (the 6.837 course without -shadows).
                    "none" => ShadowMode::None,
                    _ => {
                        return Err(value_error(format!(
                            "shadows must be \"opaque\", \"tinted\" or \"none\", not {s:?}"
                        )))
                    }
                };
            }
            "aovs" => {
                let names: Vec<String> = value.extract()?;
                for name in names {
                    match name.as_str() {
                        "depth" => cfg.aovs.depth = true,
                        "normal" => cfg.aovs.normal = true,
                        "albedo" => cfg.aovs.albedo = true,
                        "rays" => cfg.aovs.rays = true,
                        _ => {
                            return Err(value_error(format!(
                                "unknown AOV {name:?}; expected some of {AOV_NAMES:?}"
                            )))
                        }
                    }
                }
            }
            // TODO(#4): pass these through to RenderConfig when anti-aliasing lands.
            "spp" => {
                let spp: u32 = value.extract()?;
                if spp != 1 {
                    return Err(value_error(format!(
                        "spp={spp}: this build samples each pixel once at its centre; more samples per pixel arrive with anti-aliasing (issue 4)"
                    )));
                }
            }
            "sampler" | "filter" => {
                let s: String = value.extract()?;
                let default = if key == "sampler" { "center" } else { "box" };
                if s != default {
                    return Err(value_error(format!(
                        "{key}={s:?}: only {default:?} exists in this build; samplers and filters arrive with anti-aliasing (issue 4)"
                    )));
                }
            }
            _ => return Err(value_error(format!("unknown render setting {key:?}"))),
        }
    }
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// The settings of `cfg` as a dict that [`apply`] accepts (for `Scene.settings` and the CLI's
/// `--dask` path, which hands the command line's settings to Python).
pub(crate) fn to_dict<'py>(py: Python<'py>, cfg: &RenderConfig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("width", cfg.width)?;
    d.set_item("height", cfg.height)?;
    d.set_item("max_depth", cfg.max_depth)?;
    d.set_item("min_weight", cfg.min_weight)?;
    d.set_item("seed", cfg.seed)?;
    d.set_item("threads", cfg.threads)?;
    d.set_item("tile_size", cfg.tile_size)?;
    d.set_item(
        "fresnel",
        cfg.force_fresnel.map(|f| match f {
            Fresnel::None => "none",
            Fresnel::Schlick => "schlick",
            Fresnel::Exact => "exact",
        }),
    )?;
    d.set_item(
        "shadows",
        match cfg.shadows {
            ShadowMode::Opaque => "opaque",
            ShadowMode::Tinted => "tinted",
            ShadowMode::None => "none",
        },
    )?;
    let a = cfg.aovs;
    let on: Vec<&str> = AOV_NAMES
        .iter()
        .zip([a.depth, a.normal, a.albedo, a.rays])
        .filter_map(|(n, on)| on.then_some(*n))
        .collect();
    d.set_item("aovs", on)?;
    Ok(d)
}
