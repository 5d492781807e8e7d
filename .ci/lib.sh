# Sourced by .ci/run and by every .ci/setup-*.sh. Helpers for quiet, idempotent set-up.
#
# ci_on_exit CMD: run CMD (a string) when .ci/run exits, in reverse order of registration, so a
#   setup script that starts a service registers how to stop it.
# ci_quiet CMD...: run CMD with its output in a log, printed only if it fails.
# ci_apt PKG...: apt-get install the packages that are missing (one `apt-get update` per run).
CI_EXIT_CMDS=()
ci_on_exit() { CI_EXIT_CMDS=("$1" "${CI_EXIT_CMDS[@]}"); }
ci_run_exit_cmds() {
    local c
    for c in "${CI_EXIT_CMDS[@]}"; do eval "$c" || true; done
}
trap ci_run_exit_cmds EXIT

ci_quiet() {
    local log
    log=$(mktemp)
    if ! "$@" >"$log" 2>&1; then
        echo "ci: command failed: $*" >&2
        tail -n 60 "$log" >&2
        rm -f "$log"
        return 1
    fi
    rm -f "$log"
}

CI_APT_UPDATED=""
ci_apt() {
    local missing=() p
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    [ ${#missing[@]} -eq 0 ] && return 0
    if [ -z "$CI_APT_UPDATED" ]; then
        ci_quiet apt-get update
        CI_APT_UPDATED=1
    fi
    echo "ci: apt-get install ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive ci_quiet apt-get install -y --no-install-recommends "${missing[@]}"
}
