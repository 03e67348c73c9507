//! The `[render]` table's anti-aliasing keys: what they set, and the errors they give.

use std::path::Path;
use whitted_core::{FilterKind, SamplerKind};

const CAMERA: &str =
    "[camera]\ntype = \"perspective\"\nfrom = [0, 0, -5]\nlook_at = [0, 0, 0]\nfov = 40\n";

fn load(render: &str) -> Result<whitted_core::RenderConfig, String> {
    let src = format!("version = 1\n[render]\n{render}\n{CAMERA}");
    whitted_scene::load_str(&src, Path::new("t.toml"))
        .map(|l| l.config)
        .map_err(|e| e.to_string())
}

#[test]
fn sampling_keys_set_the_config() {
    let cfg =
        load("spp = 16\nsampler = \"sobol\"\nfilter = \"mitchell\"\nfilter_radius = 1.5").unwrap();
    assert_eq!(
        (cfg.sampler.kind, cfg.sampler.n_samples),
        (SamplerKind::Sobol, 16)
    );
    assert_eq!(cfg.filter.kind(), FilterKind::Mitchell);
    assert_eq!(cfg.filter.radius(), 1.5);
    assert_eq!(cfg.adaptive, None);
    // spp alone means jittered; nothing means one sample at the centre through a ½-pixel box.
    let cfg = load("spp = 9").unwrap();
    assert_eq!(cfg.sampler.kind, SamplerKind::Jittered);
    let cfg = load("").unwrap();
    assert_eq!(
        (cfg.sampler.kind, cfg.sampler.n_samples),
        (SamplerKind::Center, 1)
    );
    assert_eq!(
        (cfg.filter.kind(), cfg.filter.radius()),
        (FilterKind::Box, 0.5)
    );
    let cfg = load("filter = \"lanczos\"").unwrap();
    assert_eq!(cfg.filter.radius(), 2.0);
    let cfg = load("adaptive = { threshold = 0.05, max_depth = 3 }").unwrap();
    let a = cfg.adaptive.unwrap();
    assert_eq!((a.threshold, a.max_depth), (0.05, 3));
}

#[test]
fn bad_sampling_keys_are_located_and_explained() {
    let cases = [
        ("sampler = \"poisson\"", "unknown sampler `poisson`"),
        ("spp = 8\nsampler = \"grid\"", "square number"),
        ("spp = 0", "expected spp between 1"),
        ("filter = \"sinc\"", "unknown filter `sinc`"),
        (
            "filter = \"tent\"\nfilter_radius = 20.0",
            "radius must be between",
        ),
        ("adaptive = { threshold = -1.0 }", "threshold must be"),
        ("adaptive = { max_depth = 12 }", "at most 8"),
        ("adaptive = { depth = 2 }", "unknown field"),
    ];
    for (render, expect) in cases {
        let err = load(render).unwrap_err();
        assert!(err.contains(expect), "{render}: {err}");
        assert!(err.contains("t.toml:"), "{render}: no location in {err}");
    }
}
