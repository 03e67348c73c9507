//! How much memory this process may still take, so that work which cannot fit (a render, a
//! texture) is refused with a sentence before it starts, rather than ended by the kernel's
//! out-of-memory killer with no message.
//!
//! It is the lesser of the machine's (`MemAvailable` and `SwapFree` of `/proc/meminfo`) and its
//! control groups' (limit less usage at each level of its cgroup v2 path and of its cgroup v1
//! memory controller's: batch schedulers such as Slurm confine jobs so). Where neither can be
//! read (systems other than Linux) it is unknown, and callers refuse nothing.

use std::path::Path;

/// The bytes the process may still take, if known: see the module documentation.
pub fn available() -> Option<u64> {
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

/// `n` bytes in megabytes below a gigabyte and in gigabytes above (10⁶ and 10⁹, as `free` and
/// the kernel's messages count them).
pub fn size_text(n: u64) -> String {
    if n < 1_000_000_000 {
        format!("{:.1} MB", n as f64 / 1e6)
    } else {
        format!("{:.1} GB", n as f64 / 1e9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
