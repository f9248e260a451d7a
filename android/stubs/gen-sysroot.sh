#!/usr/bin/env bash
# Generate the stub sysroot for the no-NDK link (android/build-apk.sh).
#
# Each lib*.txt here lists, one per line, the symbols librefllab.so imports
# from that Android library ("name" for a function, "name data" for an
# object). The stubs define exactly those, as empty functions or zeroed
# objects, with the SONAME the device's library has; the app is linked
# against them with -z defs, so a symbol missing from these lists is a link
# error here and not a crash on the device. The real libraries are found at
# run time on the device; these are never shipped.
#
# A link that fails on an undefined symbol lists every one (--error-limit=0);
# add-imports.sh sorts such a list into these files.
#
# Usage: gen-sysroot.sh OUTDIR [API]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="$1"
api="${2:-26}"
lib="$out/usr/lib/aarch64-linux-android/$api"
mkdir -p "$lib" "$out/src"
# -w: the stubs redeclare libc functions as void(void) on purpose (only the names link).
cc=(clang --target="aarch64-linux-android$api" -fPIC -O0 -nostdlib -w)
for list in "$here"/lib*.txt; do
    name="$(basename "$list" .txt)"
    src="$out/src/$name.c"
    {
        echo "/* generated from android/stubs/$name.txt by gen-sysroot.sh */"
        { grep -v '^\s*\(#\|$\)' "$list" || true; } | while read -r sym kind; do
            if [ "${kind:-}" = data ]; then echo "char $sym[64];"; else echo "void $sym(void) {}"; fi
        done
    } >"$src"
    "${cc[@]}" -fuse-ld=lld -shared -Wl,-soname,"$name.so" -o "$lib/$name.so" "$src"
done
# crtbegin_so/crtend_so: the NDK's define __dso_handle (for __cxa_atexit and
# thread-local destructors) and the .init_array brackets; an empty .init_array
# needs no brackets, so __dso_handle alone.
echo 'void *__dso_handle __attribute__((visibility("hidden"))) = &__dso_handle;' >"$out/src/crtbegin_so.c"
echo '' >"$out/src/crtend_so.c"
for crt in crtbegin_so crtend_so; do
    "${cc[@]}" -c -o "$lib/$crt.o" "$out/src/$crt.c"
done
# clang asks for -lgcc and std for -lunwind: empty archives, since _Unwind_*
# come from the `unwinding` crate (feature android-unwinding) and the
# compiler-builtins crate provides what libgcc would.
for a in libgcc libunwind; do
    rm -f "$lib/$a.a"
    llvm-ar rcs "$lib/$a.a"
done
echo "stub sysroot: $out (API $api): $(ls "$lib" | tr '\n' ' ')"
