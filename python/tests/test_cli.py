"""The pip-installed `whitted` console script: the Rust CLI's subcommands and flags, in-process."""

from __future__ import annotations

import subprocess

import whitted
from conftest import console_script


def run(*args, cwd=None):
    return subprocess.run([console_script(), *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_same_subcommands_and_flags_as_the_rust_binary():
    top = run("--help")
    assert top.returncode == 0
    for sub in ("render", "info", "diff", "merge", "compare-aa"):
        assert sub in top.stdout
    r = run("render", "--help")
    assert r.returncode == 0
    for flag in ("--size", "--max-depth", "--fresnel", "--aov", "--threads", "--tile ", "--seed",
                 "--spp", "--sampler", "--filter", "--adaptive", "--dask"):
        assert flag in r.stdout, flag
    assert run("--version").stdout.startswith("whitted ")
    # The 6.837 course's command line, with its single-dash flags, is there too.
    course = run("6837", "-size", "8", "8")
    assert course.returncode == 2 and "-input" in course.stderr, course.stderr


def test_bad_input_exits_2_with_file_line_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("version = 1\n[camera]\nfov = true\n")
    r = run("render", bad, "-o", tmp_path / "x.png")
    assert r.returncode == 2
    assert f"{bad}:3:7:" in r.stderr
    assert not (tmp_path / "x.png").exists()
    assert run("render", "--size", "0x3", bad).returncode == 2
    assert run("frobnicate").returncode == 2
    assert "applies to `whitted render` only" in run("info", bad, "--dask", "tcp://127.0.0.1:1").stderr
    # A scheduler address that cannot be reached is a message and exit code 1, not a traceback
    # (a malformed one fails at once; an unreachable one after the 30 s connection timeout).
    r = run("render", bad, "--dask", "no-port-here", "-o", tmp_path / "x.png")
    assert r.returncode == 1, r.stderr
    assert r.stderr.startswith("error: cannot reach the Dask scheduler at no-port-here:"), r.stderr
    assert "Traceback" not in r.stderr


def test_info_and_diff(whitted_scene_path, tmp_path):
    info = run("info", whitted_scene_path)
    assert info.returncode == 0 and "lights     2" in info.stdout
    img = whitted.load(whitted_scene_path).render(width=16, height=8)
    whitted.save(tmp_path / "a.pfm", img)
    whitted.save(tmp_path / "b.pfm", img * 0.5)
    same = run("diff", tmp_path / "a.pfm", tmp_path / "a.pfm")
    assert same.returncode == 0 and "max abs diff    0.000000" in same.stdout
    assert "max abs diff    0.000000" not in run("diff", tmp_path / "a.pfm", tmp_path / "b.pfm").stdout


def test_tile_parts_merged_by_the_console_script_equal_the_whole(whitted_scene_path, tmp_path):
    common = ["--size", "45x27", "--tile-size", "7", "-q"]
    assert run("render", whitted_scene_path, *common, "-o", tmp_path / "whole.pfm").returncode == 0
    parts = []
    for i in range(4):
        p = tmp_path / f"p{i}.wtile"
        r = run("render", whitted_scene_path, *common, "--tile", f"{i}/4", "-o", p)
        assert r.returncode == 0, r.stderr
        parts.append(p)
    # A partial file from the CLI is a Partial in Python, and develops the same.
    py = whitted.develop([whitted.Partial.from_bytes(p.read_bytes()) for p in parts])
    r = run("merge", *parts[::-1], "-o", tmp_path / "merged.pfm", "-q")
    assert r.returncode == 0, r.stderr
    whole = (tmp_path / "whole.pfm").read_bytes()
    assert (tmp_path / "merged.pfm").read_bytes() == whole
    assert whitted.read(tmp_path / "whole.pfm").tobytes() == py.tobytes()
