#!/usr/bin/env bash
# Runs every test of whitted, from a fresh machine: this is the README's test command and what
# .ci/run calls. It installs what the tests need, then runs formatting and lint checks, the Rust
# tests (unit, property, analytic, golden-image, CLI and 6.837-suite tests), the Python package's
# tests (NumPy API, pickling, Dask clusters on 127.0.0.1), the browser test of `whitted view`, and
# the documentation build.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s (at %d s)\n' "$*" "$SECONDS"; }

step "toolchain"
cargo --version
rustc --version

step "format"
cargo fmt --all -- --check

step "lint"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "Rust tests"
cargo test --workspace --locked

step "Python package: build the extension, then pytest (Dask clusters start on 127.0.0.1)"
python3 -m pip install --quiet '.[test,dask]'
python3 -m pytest -q

step "browser test of whitted view (headless Chromium via Playwright)"
# Debian's Chromium and Playwright for Python; never `playwright install` (it downloads browsers).
if ! command -v chromium >/dev/null 2>&1; then
    apt-get update && apt-get install -y chromium
fi
python3 -m pip install --quiet playwright pytest
cargo build -p whitted-cli --locked
python3 -m pytest -q tests/browser

step "documentation"
# The libraries' API docs; the CLI is a binary whose documentation is its --help text.
RUSTDOCFLAGS=-Dwarnings cargo doc --workspace --exclude whitted-cli --no-deps --locked --quiet

step "done"
