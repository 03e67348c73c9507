#!/usr/bin/env bash
# Runs every test of whitted, from a fresh machine: this is the README's test command and what
# .ci/run calls. It installs what the tests need, then runs formatting and lint checks, the Rust
# tests (unit, property, analytic, golden-image and CLI tests) and the documentation build.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "toolchain"
cargo --version
rustc --version

step "format"
cargo fmt --all -- --check

step "lint"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "Rust tests"
cargo test --workspace --locked

step "documentation"
# The libraries' API docs; the CLI is a binary whose documentation is its --help text.
RUSTDOCFLAGS=-Dwarnings cargo doc --workspace --exclude whitted-cli --no-deps --locked --quiet

step "done"
