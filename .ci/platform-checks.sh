#!/usr/bin/env bash
# Platform checks (issue 13), called from .ci/run: the Android build and
# its .so and APK checks, then the desktop window under Xvfb on lavapipe.
# Installs its own packages (list below). Prints each step's time.
set -euo pipefail
cd "$(dirname "$0")/.."

# --- packages this script needs (installed here, after apt-get update) ---
packages=(clang lld llvm aapt zipalign apksigner android-framework-res openjdk-17-jre-headless
    xvfb imagemagick x11-utils libx11-6 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0
    libvulkan1 mesa-vulkan-drivers vulkan-validationlayers)
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${packages[@]}" >/dev/null
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || { echo "platform-checks: $p failed to install" >&2; exit 1; }; done
rustup target add aarch64-linux-android >/dev/null 2>&1
command -v keytool >/dev/null || { echo "platform-checks: no keytool (a JDK)" >&2; exit 1; }

start=$SECONDS
step() { echo "== platform: $1 ($((SECONDS - start)) s so far)"; }
fail() { echo "platform-checks: FAILED: $1" >&2; exit 1; }

step "cargo clippy --target aarch64-linux-android"
# The library and the binary: the tests' dev-dependencies (nv-flip is C++) need an Android C++ compiler.
cargo clippy --locked --target aarch64-linux-android --lib --bins --features android-unwinding -- -D warnings

step "APK, no-NDK path (android-ci profile)"
env -u ANDROID_NDK_HOME android/build-apk.sh --ci
so=target/aarch64-linux-android/android-ci/librefllab.so
apk=target/android/refllab.apk
[ -f "$apk" ] || fail "no $apk"

step ".so checks"
header="$(llvm-readelf -h "$so")"
grep -q "Machine:.*AArch64" <<<"$header" || fail ".so is not AArch64"
llvm-readelf --dyn-syms -W "$so" | awk '$5 == "GLOBAL" && $7 != "UND" {print $8}' | grep -qx "ANativeActivity_onCreate" \
    || fail ".so does not export ANativeActivity_onCreate"
needed="$(llvm-readelf -d "$so" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | sort)"
echo "NEEDED: $(echo $needed)"
for n in $needed; do
    case "$n" in libc.so | libm.so | libdl.so | liblog.so | libandroid.so) ;; *) fail ".so NEEDs $n (only libc/libm/libdl/liblog/libandroid; libvulkan is dlopened)" ;; esac
done
if llvm-readelf -d "$so" | grep -q TEXTREL; then fail ".so has TEXTREL"; fi
aligns="$(llvm-readelf -l -W "$so" | awk '$1 == "LOAD" {print $NF}')"
[ -n "$aligns" ] || fail "no LOAD segments"
for a in $aligns; do
    [ $((a)) -ge 16384 ] || fail "a LOAD segment is aligned to $a, not 16 KiB"
done
echo "LOAD alignments: $(echo $aligns)"

step "APK checks"
certs="$(apksigner verify --print-certs "$apk")" || fail "apksigner verify"
head -1 <<<"$certs"
zipalign -c 4 "$apk" || fail "zipalign -c"
badging="$(aapt dump badging "$apk")"
grep -q "native-code: 'arm64-v8a'" <<<"$badging" || fail "aapt: no native-code 'arm64-v8a'"
grep -q "launchable-activity: name='android.app.NativeActivity'" <<<"$badging" || fail "aapt: no NativeActivity"
aapt list "$apk" | grep -qx "lib/arm64-v8a/librefllab.so" || fail "the APK does not hold lib/arm64-v8a/librefllab.so"
grep -E "^(package|sdkVersion|native-code|launchable)" <<<"$badging"

step "desktop window under Xvfb on lavapipe (tests/window.rs)"
XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"
export XDG_RUNTIME_DIR
# --release: .ci/run's soak step has built the release dependencies already.
REFLLAB_REQUIRE_WINDOW=1 cargo test --locked --release --test window -- --nocapture 2>&1 | grep -E "window|FLIP|test result|panicked|FAILED|SKIPPED|validation"
step "done"
