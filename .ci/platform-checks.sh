#!/usr/bin/env bash
# Platform checks (issue 13): the Android build with its .so and APK checks,
# and the desktop window under Xvfb on lavapipe.
#
#   .ci/platform-checks.sh [--packages | --android | --window]   (none: all three)
#
# .ci/run calls --packages before its tests (so `cargo test` finds Xvfb and
# ImageMagick, and with REFLLAB_REQUIRE_WINDOW=1 runs the window test on its
# debug test build: no second build of anything) and --android after them.
# --window runs that test alone on the same debug test build, for a run of
# this script by hand. The Android part is the only extra compile: the
# no-NDK APK (the android-ci profile: dependencies built at opt-level 0),
# whose compile of the crate is also clippy's for aarch64-linux-android.
# Prints each step's time.
set -euo pipefail
cd "$(dirname "$0")/.."
. .ci/steps.sh

mode="${1:-all}"
case "$mode" in --packages | --android | --window | all) ;; *)
    echo "usage: $0 [--packages | --android | --window]" >&2
    exit 2
    ;;
esac

fail() {
    echo "platform-checks: FAILED: $1" >&2
    exit 1
}

packages() {
    step "platform: packages"
    # The Android link and the .so checks (clang, lld, llvm-readelf/llvm-ar),
    # packaging (aapt, zipalign, apksigner with framework-res, keytool from
    # the JRE), the window (Xvfb, ImageMagick's import, and the X client
    # libraries winit and the Vulkan loader open at run time), lavapipe and
    # the validation layers.
    install_packages clang lld llvm aapt zipalign apksigner android-framework-res openjdk-17-jre-headless \
        xvfb imagemagick libx11-6 libx11-xcb1 libxcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon0 libxkbcommon-x11-0 \
        libvulkan1 mesa-vulkan-drivers vulkan-validationlayers
    rustup target add aarch64-linux-android >/dev/null 2>&1
    command -v keytool >/dev/null || fail "no keytool (a JDK)"
}

android() {
    step "platform: APK, no-NDK path (android-ci profile), with clippy for aarch64-linux-android"
    # One compile for both: the crate goes through clippy-driver with -D
    # warnings (what `cargo clippy --target aarch64-linux-android --lib`
    # runs) while the dependencies are built for the .so. A separate
    # `cargo clippy` would check every dependency a second time. The library
    # is where the Android code is; the binary (src/main.rs and the *_cmd
    # files, no cfg of their own) is linted by the host clippy, and the tests'
    # dev-dependencies (nv-flip is C++) would need an Android C++ compiler.
    env -u ANDROID_NDK_HOME android/build-apk.sh --ci --clippy
    local so=target/aarch64-linux-android/android-ci/librefllab.so
    local apk=target/android/refllab.apk
    [ -f "$apk" ] || fail "no $apk"

    step "platform: .so checks"
    # Each tool's output is read whole before it is searched: with pipefail,
    # `llvm-readelf ... | grep -q` fails at random, because llvm-readelf
    # writes line by line, and once grep -q has matched and exited its next
    # write hits a closed pipe and it exits 74, the pipeline's status (372 of
    # 1000 runs on a loaded host). That failed CI once.
    local header dynsyms dynamic
    header="$(llvm-readelf -h "$so")" || fail "llvm-readelf -h"
    dynsyms="$(llvm-readelf --dyn-syms -W "$so")" || fail "llvm-readelf --dyn-syms"
    dynamic="$(llvm-readelf -d "$so")" || fail "llvm-readelf -d"
    grep -q "Machine:.*AArch64" <<<"$header" || fail ".so is not AArch64"
    awk '$5 == "GLOBAL" && $7 != "UND" && $8 == "ANativeActivity_onCreate" {found = 1} END {exit !found}' <<<"$dynsyms" \
        || fail ".so does not export ANativeActivity_onCreate"
    local needed n
    needed="$(sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' <<<"$dynamic" | sort)"
    echo "NEEDED: $(echo $needed)"
    for n in $needed; do
        case "$n" in libc.so | libm.so | libdl.so | liblog.so | libandroid.so) ;; *) fail ".so NEEDs $n (only libc/libm/libdl/liblog/libandroid; libvulkan is dlopened)" ;; esac
    done
    if grep -q TEXTREL <<<"$dynamic"; then fail ".so has TEXTREL"; fi
    local aligns a
    aligns="$(llvm-readelf -l -W "$so" | awk '$1 == "LOAD" {print $NF}')"
    [ -n "$aligns" ] || fail "no LOAD segments"
    for a in $aligns; do
        [ $((a)) -ge 16384 ] || fail "a LOAD segment is aligned to $a, not 16 KiB"
    done
    echo "LOAD alignments: $(echo $aligns)"

    step "platform: APK checks"
    local certs badging
    certs="$(apksigner verify --print-certs "$apk")" || fail "apksigner verify"
    head -1 <<<"$certs"
    zipalign -c 4 "$apk" || fail "zipalign -c"
    badging="$(aapt dump badging "$apk")"
    grep -q "native-code: 'arm64-v8a'" <<<"$badging" || fail "aapt: no native-code 'arm64-v8a'"
    grep -q "launchable-activity: name='android.app.NativeActivity'" <<<"$badging" || fail "aapt: no NativeActivity"
    local listing
    listing="$(aapt list "$apk")" || fail "aapt list"
    grep -qx "lib/arm64-v8a/librefllab.so" <<<"$listing" || fail "the APK does not hold lib/arm64-v8a/librefllab.so"
    grep -E "^(package|sdkVersion|native-code|launchable)" <<<"$badging"
}

window() {
    step "platform: desktop window under Xvfb on lavapipe (tests/integration/window.rs, debug test build)"
    private_runtime_dir
    # The test starts its own Xvfb; REFLLAB_REQUIRE_WINDOW=1 makes a skip a failure.
    REFLLAB_REQUIRE_WINDOW=1 cargo test --locked --test integration -- window:: --nocapture 2>&1 \
        | grep -E "window|FLIP|overlay|test result|panicked|FAILED|SKIPPED|validation"
}

case "$mode" in
    --packages) packages ;;
    --android) android ;;
    --window) window ;;
    all)
        packages
        android
        window
        ;;
esac
step "platform: done ($mode)"
