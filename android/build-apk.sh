#!/usr/bin/env bash
# Build a signed arm64-v8a APK of refllab: target/android/refllab.apk.
#
#   android/build-apk.sh [--ci] [--clippy] [--scene FILE.glb]
#
# --ci builds with the android-ci profile (opt-level 0: every dependency is
# compiled again for aarch64, and CI only needs the checks to see a real
# .so); --clippy compiles the crate through clippy-driver with -D warnings,
# which is what `cargo clippy --target aarch64-linux-android --lib` runs,
# in the same compile (cargo clippy would check every dependency once more
# for a second, metadata-only build); --scene ships FILE.glb as
# assets/scene.glb, which the app loads instead of the built-in room.
#
# With ANDROID_NDK_HOME set, the NDK's clang links (and its libunwind).
# Without it (these machines have none), Debian's clang and lld link against
# a stub sysroot generated from android/stubs/*.txt, with -z defs so a new
# undefined symbol fails here; _Unwind_* then come from the `unwinding`
# crate (feature android-unwinding). Both paths link with
# -z max-page-size=16384 (16 KiB pages, required on new devices).
#
# Needs: rustup target aarch64-linux-android, clang, lld, llvm (ar, strip),
# aapt, zipalign, apksigner, android-framework-res, keytool (a JDK).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
profile=release
scene=""
lint=()
while [ $# -gt 0 ]; do
    case "$1" in
        --ci) profile=android-ci ;;
        --clippy) lint=(-D warnings) ;;
        --scene) scene="$2"; shift ;;
        *) echo "usage: $0 [--ci] [--clippy] [--scene FILE.glb]" >&2; exit 2 ;;
    esac
    shift
done
target=aarch64-linux-android
api=26
out="$root/target/android"
mkdir -p "$out"
features=()
link=(-C link-arg=-Wl,-z,max-page-size=16384 -C link-arg=-Wl,-z,defs -C link-arg=-Wl,--error-limit=0 -C strip=debuginfo)
if [ -n "${ANDROID_NDK_HOME:-}" ]; then
    linker="$(echo "$ANDROID_NDK_HOME"/toolchains/llvm/prebuilt/*/bin/aarch64-linux-android$api-clang)"
    [ -x "$linker" ] || { echo "build-apk: no $linker" >&2; exit 1; }
    echo "build-apk: linking with the NDK ($linker)"
else
    sysroot="$out/sysroot"
    android/stubs/gen-sysroot.sh "$sysroot" "$api"
    lib="$sysroot/usr/lib/aarch64-linux-android/$api"
    linker=clang
    # clang 14 names crtbegin_so.o bare (unresolved) for Android: give ours by path.
    link+=(-C link-arg=--target=$target$api -C link-arg=-fuse-ld=lld -C link-arg=--sysroot="$sysroot"
        -C link-arg=-nostartfiles -C link-arg="$lib/crtbegin_so.o" -C link-arg=-L"$lib")
    features=(--features android-unwinding)
    echo "build-apk: no ANDROID_NDK_HOME: Debian clang + lld against the stub sysroot"
fi
export CARGO_TARGET_AARCH64_LINUX_ANDROID_LINKER="$linker"
export CARGO_TARGET_AARCH64_LINUX_ANDROID_RUSTFLAGS="${link[*]}"
if [ ${#lint[@]} -gt 0 ]; then
    # Only workspace crates go through the wrapper; dependencies are compiled as usual.
    export RUSTC_WORKSPACE_WRAPPER="${CLIPPY_DRIVER:-clippy-driver}"
    echo "build-apk: clippy lints on the crate, denied (${RUSTC_WORKSPACE_WRAPPER})"
fi
cargo rustc --locked --lib --crate-type cdylib --target "$target" --profile "$profile" "${features[@]}" -- "${lint[@]}"
so="$root/target/$target/$profile/librefllab.so"

stage="$out/stage"
rm -rf "$stage" "$out"/*.apk.tmp
mkdir -p "$stage/lib/arm64-v8a"
cp "$so" "$stage/lib/arm64-v8a/librefllab.so"
assets=()
if [ -n "$scene" ]; then
    mkdir -p "$stage/assets"
    cp "$scene" "$stage/assets/scene.glb"
    assets=(-A "$stage/assets")
fi
aapt package -f -M android/AndroidManifest.xml -I /usr/share/android-framework-res/framework-res.apk "${assets[@]}" -F "$out/unaligned.apk.tmp"
(cd "$stage" && aapt add "$out/unaligned.apk.tmp" lib/arm64-v8a/librefllab.so >/dev/null)
zipalign -f -p 4 "$out/unaligned.apk.tmp" "$out/aligned.apk.tmp"
keystore="$out/debug.keystore"
if [ ! -f "$keystore" ]; then
    keytool -genkeypair -keystore "$keystore" -storepass android -keypass android -alias androiddebugkey \
        -keyalg RSA -keysize 2048 -validity 10000 -dname "CN=Android Debug,O=Android,C=US" >/dev/null 2>&1
fi
apksigner sign --ks "$keystore" --ks-pass pass:android --key-pass pass:android --out "$out/refllab.apk" "$out/aligned.apk.tmp"
rm -f "$out"/*.apk.tmp "$out"/refllab.apk.idsig
echo "build-apk: wrote $out/refllab.apk ($(du -h "$out/refllab.apk" | cut -f1), $profile)"
