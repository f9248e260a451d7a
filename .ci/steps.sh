# Sourced by .ci/run and .ci/platform-checks.sh: `step NAME` ends the step
# before it (printing how long it took) and starts NAME; `step done` ends
# the last one and prints the total. Each line carries the UTC time and the
# load average, since the CI machine may be shared and its speed varies, and
# the free disk, since a full one once failed a run.
ci_t0=$SECONDS
ci_step_start=$SECONDS
ci_step_name=""
step() {
    local now=$SECONDS
    if [ -n "$ci_step_name" ]; then
        echo "== [$ci_step_name: $((now - ci_step_start)) s]"
    fi
    ci_step_name="$1"
    ci_step_start=$now
    echo "== $1 ($(date -u +%H:%M:%S) UTC, $((now - ci_t0)) s in, load $(cut -d' ' -f1-3 /proc/loadavg), $(df -h --output=avail . | tail -n 1 | tr -d ' ') free)"
}

# `install_packages PKG...`: apt-get install them (after one apt-get update
# per CI run: the flag is exported to the scripts this one calls), then
# fail unless dpkg says each is installed.
install_packages() {
    local sudo=""
    if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
    if [ -z "${CI_APT_UPDATED:-}" ]; then
        $sudo apt-get update -qq
        export CI_APT_UPDATED=1
    fi
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "$@" >/dev/null
    local p
    for p in "$@"; do
        dpkg -s "$p" >/dev/null 2>&1 || { echo "CI: $p failed to install" >&2; exit 1; }
    done
}

# A private runtime dir silences the Vulkan loader's warning.
private_runtime_dir() {
    if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "$XDG_RUNTIME_DIR" ]; then
        XDG_RUNTIME_DIR="$(mktemp -d)"
    fi
    chmod 700 "$XDG_RUNTIME_DIR"
    export XDG_RUNTIME_DIR
}
