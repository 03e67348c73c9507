//! Refusing, before rendering, an image this machine cannot hold.
//!
//! The image's size is limited per side ([`whitted_core::MAX_IMAGE_SIDE`]), but not by what the
//! machine has: a 32768×32768 render with every output variable needs about 80 GB at its peak,
//! and on a 24 GB machine the system ended it with no message (the kernel's out-of-memory
//! killer). [`check`] compares [`RenderConfig::peak_memory`] with the memory the process may
//! still take and, if it does not fit, says so before any work is done.
//!
//! What the process may take is the lesser of the machine's (`MemAvailable` and `SwapFree` of
//! `/proc/meminfo`) and its control groups' (limit less usage at each level of its cgroup v2 path
//! and of its cgroup v1 memory controller's: batch schedulers such as Slurm confine jobs so).
//! Where neither can be read (systems other than Linux), nothing is refused.

use std::path::Path;
use whitted_core::{RenderConfig, TileRect};

/// `Err` with a sentence when a render under `cfg` cannot fit in the memory the process may
/// still take; `Ok` when it fits or that memory is unknown.
pub fn check(cfg: &RenderConfig) -> Result<(), String> {
    check_against(cfg, "render", 0, available())
}

/// [`check`] for `whitted merge`, which holds the parts' tiles (about `parts_bytes`, the size of
/// their files) besides the film.
pub(crate) fn check_merge(cfg: &RenderConfig, parts_bytes: u64) -> Result<(), String> {
    check_against(cfg, "merge", parts_bytes, available())
}

/// [`check`] for `whitted render --tile I/N`, which holds the part's tiles `rects` and then their
/// file's bytes, about as many.
pub(crate) fn check_part(cfg: &RenderConfig, rects: &[TileRect]) -> Result<(), String> {
    check_part_against(cfg, rects, available())
}

/// [`check_part`] against `available` bytes (`None`: unknown).
fn check_part_against(
    cfg: &RenderConfig,
    rects: &[TileRect],
    available: Option<u64>,
) -> Result<(), String> {
    let need = 2 * cfg.tiles_memory(rects);
    match available {
        Some(have) if need > have => Err(format!(
            "this part of a {}x{} render needs about {} of memory but {} are available; split \
             the render into more parts (--tile I/N with a larger N)",
            cfg.width,
            cfg.height,
            gigabytes(need),
            gigabytes(have),
        )),
        _ => Ok(()),
    }
}

/// [`check`] of the `what` ("render", "merge") of an image under `cfg`, needing `extra` bytes
/// besides the film, against `available` bytes (`None`: unknown).
fn check_against(
    cfg: &RenderConfig,
    what: &str,
    extra: u64,
    available: Option<u64>,
) -> Result<(), String> {
    let need = cfg.peak_memory() + extra;
    let a = cfg.aovs;
    let aovs = [a.depth, a.normal, a.albedo, a.rays, a.samples, a.ao]
        .iter()
        .filter(|on| **on)
        .count();
    match available {
        Some(have) if need > have => Err(format!(
            "a {}x{} {what}{} needs about {} of memory ({} bytes per pixel) but {} are \
             available; render it at a smaller size",
            cfg.width,
            cfg.height,
            match aovs {
                0 => String::new(),
                1 => " with 1 output variable".to_string(),
                n => format!(" with {n} output variables"),
            },
            gigabytes(need),
            need / (u64::from(cfg.width) * u64::from(cfg.height)),
            gigabytes(have),
        )),
        _ => Ok(()),
    }
}

/// `n` bytes in gigabytes (10⁹), as `free -g` and the kernel's messages count them.
fn gigabytes(n: u64) -> String {
    format!("{:.1} GB", n as f64 / 1e9)
}

/// The bytes the process may still take, if known: see the module documentation.
fn available() -> Option<u64> {
    let machine = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| meminfo_available(&text));
    let group = std::fs::read_to_string("/proc/self/cgroup")
        .ok()
        .and_then(|text| cgroup_available(&text, Path::new("/sys/fs/cgroup")));
    match (machine, group) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// `MemAvailable + SwapFree` from the text of `/proc/meminfo` (in kB there).
fn meminfo_available(text: &str) -> Option<u64> {
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name)?.strip_prefix(':'))
            .and_then(|rest| rest.trim().strip_suffix("kB"))
            .and_then(|kb| kb.trim().parse::<u64>().ok())
            .map(|kb| kb * 1024)
    };
    Some(field("MemAvailable")? + field("SwapFree").unwrap_or(0))
}

/// The least room (limit less usage) along the process's control-group paths named in `cgroup`
/// (the text of `/proc/self/cgroup`), under `root` (`/sys/fs/cgroup`): cgroup v2's `0::/PATH`
/// (`memory.max`, `memory.current`) and cgroup v1's memory controller, `N:memory:/PATH` under
/// `root/memory` (`memory.limit_in_bytes`, `memory.usage_in_bytes`). `None` when no level has a
/// limit or the files are not there.
fn cgroup_available(cgroup: &str, root: &Path) -> Option<u64> {
    let mut least: Option<u64> = None;
    for line in cgroup.lines() {
        let mut fields = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) =
            (fields.next(), fields.next(), fields.next())
        else {
            continue;
        };
        let (base, limit, usage) = if controllers.is_empty() {
            (root.to_path_buf(), "memory.max", "memory.current")
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                root.join("memory"),
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            )
        } else {
            continue;
        };
        if let Some(room) = least_room(&base, path.trim(), limit, usage) {
            least = Some(least.map_or(room, |l| l.min(room)));
        }
    }
    least
}

/// The least `limit − usage` over the directories from `base/path` up to `base` (a level without
/// a numeric limit, such as v2's `max`, does not count).
fn least_room(base: &Path, path: &str, limit: &str, usage: &str) -> Option<u64> {
    let mut dir = base.join(path.trim_start_matches('/'));
    let mut least: Option<u64> = None;
    loop {
        let read = |name: &str| {
            std::fs::read_to_string(dir.join(name))
                .ok()
                .and_then(|t| t.trim().parse::<u64>().ok())
        };
        if let (Some(max), Some(current)) = (read(limit), read(usage)) {
            let room = max.saturating_sub(current);
            least = Some(least.map_or(room, |l| l.min(room)));
        }
        if dir == base || !dir.pop() || !dir.starts_with(base) {
            break;
        }
    }
    least
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(width: u32, height: u32, all_aovs: bool) -> RenderConfig {
        let mut c = RenderConfig {
            width,
            height,
            ..RenderConfig::default()
        };
        if all_aovs {
            let a = &mut c.aovs;
            (a.depth, a.normal, a.albedo, a.rays, a.samples, a.ao) =
                (true, true, true, true, true, true);
        }
        c
    }

    #[test]
    fn a_render_that_does_not_fit_is_refused_with_its_figures() {
        let big = cfg(32768, 32768, true);
        let msg = check_against(&big, "render", 0, Some(24_000_000_000)).unwrap_err();
        assert!(
            msg.starts_with("a 32768x32768 render with 6 output variables needs about"),
            "{msg}"
        );
        assert!(msg.contains("but 24.0 GB are available"), "{msg}");
        // What fits, or where the memory is unknown, is not refused.
        let need = big.peak_memory();
        assert!(check_against(&big, "render", 0, Some(need)).is_ok());
        assert!(check_against(&big, "render", 0, None).is_ok());
        assert!(check_against(&cfg(1920, 1080, false), "render", 0, Some(24_000_000_000)).is_ok());
        // A merge also holds its parts.
        let msg = check_against(&big, "merge", 1, Some(need)).unwrap_err();
        assert!(
            msg.starts_with("a 32768x32768 merge with 6 output variables"),
            "{msg}"
        );
    }

    #[test]
    fn a_part_that_does_not_fit_is_refused() {
        let big = cfg(32768, 32768, false);
        let all = whitted_core::tiles(&big);
        // A box filter reaches no neighbour: the sums cover the tiles' own pixels, 32 bytes
        // each, and the part's file as many again.
        assert_eq!(big.tiles_memory(&all), 32768 * 32768 * 32);
        let msg = check_part_against(&big, &all, Some(24_000_000_000)).unwrap_err();
        assert!(
            msg.contains("needs about 68.7 GB of memory but 24.0 GB are available"),
            "{msg}"
        );
        assert!(msg.contains("--tile I/N with a larger N"), "{msg}");
        let eighth = &all[..all.len() / 8];
        assert!(check_part_against(&big, eighth, Some(24_000_000_000)).is_ok());
    }

    #[test]
    fn meminfo_gives_available_memory_and_free_swap() {
        let text = "MemTotal:       24570000 kB\nMemFree:         1000 kB\nMemAvailable:   20000000 kB\nSwapTotal: 0 kB\nSwapFree:        4000 kB\n";
        assert_eq!(meminfo_available(text), Some((20_000_000 + 4_000) * 1024));
        assert_eq!(meminfo_available("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn the_tightest_cgroup_level_counts() {
        let root = tempfile::tempdir().unwrap();
        let job = root.path().join("slurm/job_7");
        std::fs::create_dir_all(&job).unwrap();
        let write = |dir: &Path, max: &str, current: &str| {
            std::fs::write(dir.join("memory.max"), max).unwrap();
            std::fs::write(dir.join("memory.current"), current).unwrap();
        };
        write(&job, "max\n", "100\n");
        assert_eq!(cgroup_available("0::/slurm/job_7\n", root.path()), None);
        write(&root.path().join("slurm"), "8000\n", "3000\n");
        assert_eq!(
            cgroup_available("0::/slurm/job_7\n", root.path()),
            Some(5000)
        );
        write(&job, "4000\n", "1000\n");
        assert_eq!(
            cgroup_available("0::/slurm/job_7\n", root.path()),
            Some(3000)
        );
        // cgroup v1's memory controller, as on this project's build machine (whose limit is
        // 2⁶³ − 4096, that is none): the lesser of the two versions' room counts.
        let v1 = root.path().join("memory/jobs/7");
        std::fs::create_dir_all(&v1).unwrap();
        std::fs::write(v1.join("memory.limit_in_bytes"), "2500\n").unwrap();
        std::fs::write(v1.join("memory.usage_in_bytes"), "500\n").unwrap();
        let both = "9:pids:/\n4:memory:/jobs/7\n0::/slurm/job_7\n";
        assert_eq!(cgroup_available(both, root.path()), Some(2000));
        assert_eq!(
            cgroup_available("4:cpu,memory:/jobs/7\n", root.path()),
            Some(2000)
        );
        assert_eq!(cgroup_available("4:cpu:/jobs/7\n", root.path()), None);
    }
}
