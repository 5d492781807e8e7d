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

# ci_tools_pip SPEC...: pip install SPEC into the CI tools venv ($SPECGRAPH_CI_TOOLS/venv,
#   default /opt/specgraph-ci/venv; the one setup-cluster.sh uses), quietly, once per SPEC list
#   (a stamp file records it). Sets CI_TOOLS_VENV to the venv.
ci_tools_pip() {
    local tools="${SPECGRAPH_CI_TOOLS:-/opt/specgraph-ci}"
    CI_TOOLS_VENV="$tools/venv"
    local stamp
    stamp="$CI_TOOLS_VENV/.pip-$(printf '%s ' "$@" | md5sum | cut -c1-16)"
    [ -e "$stamp" ] && return 0
    command -v python3 >/dev/null || ci_apt python3 || return 1
    python3 -c 'import venv, ensurepip' 2>/dev/null || ci_apt python3-venv || return 1
    mkdir -p "$tools"
    [ -x "$CI_TOOLS_VENV/bin/python" ] || ci_quiet python3 -m venv "$CI_TOOLS_VENV" || return 1
    echo "ci: pip install $* into $CI_TOOLS_VENV"
    ci_quiet "$CI_TOOLS_VENV/bin/python" -m pip install --quiet --disable-pip-version-check "$@" \
        || return 1
    touch "$stamp"
}
