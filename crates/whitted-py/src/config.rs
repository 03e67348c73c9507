//! Render settings from Python: a dict of keyword arguments applied over a scene's own settings.
//!
//! The keys are `RenderConfig`'s field names (`width`, `height`, `max_depth`, `min_weight`,
//! `seed`, `threads`, `tile_size`, `aovs`, `fresnel`, `shadows`, `filter`, `adaptive`), plus `spp`
//! and `sampler` for `sampler`'s count and pattern. They mean what `whitted render`'s flags of the
//! same names mean, parsed by the same functions (`whitted_cli::flags`): `filter="mitchell:1.5"`
//! is `--filter mitchell:1.5`, `adaptive="0.1:2"` is `--adaptive 0.1:2`, and `spp=16` without a
//! sampler means jittered. `None` means "keep the scene's value". This module is the one to change
//! when `RenderConfig` grows.

use crate::error::value_error;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use whitted_cli::flags;
use whitted_core::{Fresnel, RenderConfig, SamplerKind, ShadowMode};

/// Names of the output variables, in the order they are reported.
pub(crate) const AOV_NAMES: [&str; 6] = ["depth", "normal", "albedo", "rays", "samples", "ao"];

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
    // spp and sampler are applied together after the loop, as the command line's flags are.
    let (mut spp, mut sampler) = (None, None);
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let key = key.as_str();
        if value.is_none() {
            continue;
        }
        match key {
            "width" => cfg.width = setting(key, &value)?,
            "height" => cfg.height = setting(key, &value)?,
            "max_depth" => cfg.max_depth = setting(key, &value)?,
            "min_weight" => cfg.min_weight = setting(key, &value)?,
            "seed" => cfg.seed = setting(key, &value)?,
            "threads" => cfg.threads = Some(setting(key, &value)?),
            "tile_size" => cfg.tile_size = setting(key, &value)?,
            "fresnel" => {
                let s: String = setting(key, &value)?;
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
                let s: String = setting(key, &value)?;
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
                let names: Vec<String> = setting(key, &value)?;
                for name in names {
                    match name.as_str() {
                        "depth" => cfg.aovs.depth = true,
                        "normal" => cfg.aovs.normal = true,
                        "albedo" => cfg.aovs.albedo = true,
                        "rays" => cfg.aovs.rays = true,
                        "samples" => cfg.aovs.samples = true,
                        "ao" => cfg.aovs.ao = true,
                        _ => {
                            return Err(value_error(format!(
                                "unknown AOV {name:?}; expected some of {AOV_NAMES:?}"
                            )))
                        }
                    }
                }
            }
            "spp" => spp = Some(setting::<u32>(key, &value)?),
            "sampler" => {
                let s: String = setting(key, &value)?;
                sampler = Some(SamplerKind::from_name(&s).ok_or_else(|| {
                    value_error(format!(
                        "unknown sampler {s:?}; expected center, grid, random, jittered, halton or sobol"
                    ))
                })?);
            }
            "filter" => {
                let s: String = setting(key, &value)?;
                cfg.filter = flags::parse_filter(&s).map_err(value_error)?;
            }
            "adaptive" => {
                // A threshold alone, or "THRESHOLD[:MAXDEPTH]"; False turns it off.
                let spec = if let Ok(on) = value.extract::<bool>() {
                    if on {
                        return Err(value_error(
                            "adaptive=True: give the contrast threshold, e.g. adaptive=0.1 or \"0.1:2\"",
                        ));
                    }
                    cfg.adaptive = None;
                    continue;
                } else if let Ok(t) = value.extract::<f64>() {
                    t.to_string()
                } else {
                    setting::<String>(key, &value)?
                };
                cfg.adaptive = Some(flags::parse_adaptive(&spec).map_err(value_error)?);
            }
            _ => return Err(value_error(format!("unknown render setting {key:?}"))),
        }
    }
    flags::apply_sampler(&mut cfg, spp, sampler);
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// `value` as the setting `key`'s type. PyO3's error (a `TypeError` or `OverflowError`) is kept,
/// with the setting named: its own message alone, such as "out of range integral type conversion
/// attempted" for `max_depth=-1`, does not say which of the keyword arguments was wrong.
fn setting<'a, 'py, T>(key: &str, value: &'a Bound<'py, PyAny>) -> PyResult<T>
where
    T: FromPyObject<'a, 'py>,
    T::Error: Into<PyErr>,
{
    value.extract::<T>().map_err(|e| {
        let (e, py) = (e.into(), value.py());
        PyErr::from_type(
            e.get_type(py),
            format!("render setting {key:?}: {}", e.value(py)),
        )
    })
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
    d.set_item("spp", cfg.sampler.n_samples)?;
    d.set_item("sampler", cfg.sampler.kind.name())?;
    // The form `filter=` and `--filter` accept; the radius only when it is not the default.
    let (kind, radius) = (cfg.filter.kind(), cfg.filter.radius());
    d.set_item(
        "filter",
        if radius == kind.default_radius() {
            kind.name().to_string()
        } else {
            format!("{}:{radius}", kind.name())
        },
    )?;
    d.set_item(
        "adaptive",
        cfg.adaptive
            .map(|a| format!("{}:{}", a.threshold, a.max_depth)),
    )?;
    let a = cfg.aovs;
    let on: Vec<&str> = AOV_NAMES
        .iter()
        .zip([a.depth, a.normal, a.albedo, a.rays, a.samples, a.ao])
        .filter_map(|(n, on)| on.then_some(*n))
        .collect();
    d.set_item("aovs", on)?;
    Ok(d)
}
