#!/usr/bin/env bash
# Clippy's negative control for CI's linted test compile (.ci/run): with the
# RUSTC_WORKSPACE_WRAPPER and CLIPPY_ARGS that .ci/run exports, a throwaway
# crate with one planted lint (`clone` on an i32) must fail to build, and
# the same crate without it must build. This proves the wrapper and the
# denied warnings reach cargo's compile, so a green test step means a clean
# clippy, without checking the whole dependency tree a second time.
set -euo pipefail
: "${RUSTC_WORKSPACE_WRAPPER:?export it first (see .ci/run)}"
: "${CLIPPY_ARGS:?export it first (see .ci/run)}"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
mkdir -p "$dir/src"
cat > "$dir/Cargo.toml" <<'TOML'
[package]
name = "clippy-control"
version = "0.0.0"
edition = "2021"
[workspace]
TOML
build() {
    echo "pub fn f(x: i32) -> i32 { $1 }" > "$dir/src/lib.rs"
    CARGO_TARGET_DIR="$dir/target" cargo build --quiet --manifest-path "$dir/Cargo.toml" 2>"$dir/log"
}
if build "x.clone()"; then
    echo "clippy control: the planted lint was NOT caught: the linted compile lints nothing" >&2
    exit 1
fi
grep -q "clone_on_copy" "$dir/log" || { cat "$dir/log" >&2; echo "clippy control: failed, but not on the planted lint" >&2; exit 1; }
build "x" || { cat "$dir/log" >&2; echo "clippy control: the clean crate failed" >&2; exit 1; }
echo "clippy control: planted lint denied (clippy::clone_on_copy), clean crate builds"
