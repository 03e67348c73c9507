//! Area lights, ambient occlusion and the environment through scene files: what is read, and
//! bad input reported at its line and column.

use std::path::Path;
use whitted_core::{AreaShape, IntegratorKind, Light};
use whitted_scene::load_str;

const HEAD: &str = "version = 1\n[camera]\ntype = \"perspective\"\nlook_at = [0, 0, 1]\nfov = 40\n";

fn load(rest: &str) -> Result<whitted_scene::LoadedScene, whitted_scene::LoadError> {
    load_str(&format!("{HEAD}{rest}"), Path::new("/nonexistent/s.toml"))
}

/// 1-based (line, column) of the first `needle` after the first `after` in the scene text.
fn at(rest: &str, after: &str, needle: &str) -> (usize, usize) {
    let src = format!("{HEAD}{rest}");
    let start = src.find(after).unwrap();
    let i = start + src[start..].find(needle).unwrap();
    let line = src[..i].matches('\n').count() + 1;
    let col = i - src[..i].rfind('\n').map_or(0, |j| j + 1) + 1;
    (line, col)
}

#[test]
fn area_lights_ao_and_integrator_are_read() {
    let s = load(
        "[render]\nao = { samples = 8, max_distance = 2.5 }\nintegrator = \"ao\"\n\
         [[lights]]\ntype = \"rect\"\ncorner = [0, 3, 0]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 2]\nsamples = 9\n\
         [[lights]]\ntype = \"disk\"\nposition = [0, 3, 0]\nnormal = [0, -2, 0]\nradius = 0.5\nvisible = false\n\
         [[lights]]\ntype = \"sphere\"\nposition = [1, 3, 0]\nradius = 0.25\n",
    )
    .unwrap();
    let ao = s.config.ao.unwrap();
    assert_eq!((ao.samples, ao.max_distance), (8, 2.5));
    assert_eq!(s.config.integrator, IntegratorKind::AmbientOcclusion);
    let kinds: Vec<_> = s
        .scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Area(a) => (a.samples, a.visible, a.shape),
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!((kinds[0].0, kinds[0].1), (9, true));
    assert!(
        matches!(kinds[1].2, AreaShape::Disk { normal, radius, .. } if normal.y == -1.0 && radius == 0.5)
    );
    assert_eq!((kinds[1].0, kinds[1].1), (16, false));
    assert!(matches!(kinds[2].2, AreaShape::Sphere { radius, .. } if radius == 0.25));
}

#[test]
fn bad_lights_and_settings_are_errors_at_their_place() {
    let cases = [
        (
            "[[lights]]\ntype = \"rect\"\ncorner = [0, 3, 0]\nedge_u = [1, 0, 0]\nedge_v = [2, 0, 0]\n",
            ("edge_v", "[2"),
            "parallel",
        ),
        (
            "[[lights]]\ntype = \"disk\"\nposition = [0, 3, 0]\nnormal = [0, -1, 0]\nradius = -1\n",
            ("radius", "-1"),
            "positive radius",
        ),
        (
            "[[lights]]\ntype = \"sphere\"\nposition = [0, 3, 0]\nradius = 1\nsamples = 0\n",
            ("samples", "0"),
            "samples between 1",
        ),
        (
            "[render]\nintegrator = \"path\"\n",
            ("integrator", "\"path\""),
            "unknown integrator",
        ),
        (
            "[render]\nao = { samples = 0 }\n",
            ("ao", "{ samples"),
            "1 to 4096 samples",
        ),
        (
            "[environment]\nfile = \"missing.exr\"\n",
            ("file", "\"missing.exr\""),
            "environment `missing.exr`",
        ),
    ];
    for (rest, (after, needle), message) in cases {
        let e = load(rest).unwrap_err();
        let (line, col) = at(rest, after, needle);
        assert_eq!((e.line(), e.column()), (Some(line), Some(col)), "{e}");
        assert!(e.message.contains(message), "{e}");
    }
    // Area-light keys on a point light are refused, at the light.
    let e = load("[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nsamples = 4\n").unwrap_err();
    assert!(e.message.contains("no field"), "{e}");
}
