#!/usr/bin/env bash
# Sort symbol names (one per line on stdin, e.g. the "undefined symbol: X"
# lines of a failed -z defs link, piped through `sed -n 's/.*undefined symbol: //p'`)
# into the stub lists by the library that exports them on Android, and
# keep each list sorted and unique. Review the result: the rules are by
# name (bionic's split between libc, libm and libdl, the NDK's A* and
# __android_log_* families).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
math='^(a?(sin|cos|tan)h?|sincos|atan2|exp(2|m1)?|log(2|10|1p)?|pow|sqrt|cbrt|hypot|fmod|fma|fmin|fmax|fdim|round|lround|trunc|floor|ceil|ldexp|frexp|modf|scalbn|nextafter|copysign|remainder|erfc?|tgamma|lgamma(_r)?|rint|nearbyint)f?$'
while read -r sym; do
    [ -n "$sym" ] || continue
    case "$sym" in
        __android_log_*) lib=liblog ;;
        dlopen | dlsym | dlclose | dlerror | dladdr | dl_iterate_phdr | dlvsym) lib=libdl ;;
        A[A-Z]*_*) lib=libandroid ;;
        *) if grep -Eq "$math" <<<"$sym"; then lib=libm; else lib=libc; fi ;;
    esac
    kind=""
    case "$sym" in environ | __progname | __sF) kind=" data" ;; esac
    echo "$sym$kind" >>"$here/$lib.txt"
done
for f in "$here"/lib*.txt; do
    { grep '^#' "$f" || true; grep -v '^#' "$f" | grep -v '^\s*$' | sort -u || true; } >"$f.new"
    mv "$f.new" "$f"
done
wc -l "$here"/lib*.txt
