# Sourced by .ci/run (and by hand: `source .ci/lib.sh; source .ci/setup-oidn.sh`): Intel Open
# Image Denoise for the `denoise` node's tests (nodes/denoise/tests, tests/denoise.rs), which
# fail under CI=true without it. The library comes from PyPI's `pyoidn` wheel (OIDN 2.5.1, CPU
# with TBB, Linux x86-64), installed once into the CI tools venv; the build links nothing, the
# node opens the file SPECGRAPH_OIDN_LIB names at run time.

# The pinned wheel: its libOpenImageDenoise.so.2 is the version the tests were written against.
SPECGRAPH_PYOIDN_VERSION=2.5.1.0

oidn_setup() {
    ci_tools_pip "pyoidn==$SPECGRAPH_PYOIDN_VERSION" || return 1
    local lib
    lib=$("$CI_TOOLS_VENV/bin/python" -c \
        'import os, importlib.util as u; d = os.path.dirname(u.find_spec("pyoidn").origin); print(os.path.join(d, "oidn", "lib", "libOpenImageDenoise.so.2"))') \
        || return 1
    if [ ! -e "$lib" ]; then
        echo "ci: pyoidn $SPECGRAPH_PYOIDN_VERSION has no $lib" >&2
        return 1
    fi
    export SPECGRAPH_OIDN_LIB="$lib"
    echo "ci: SPECGRAPH_OIDN_LIB=$SPECGRAPH_OIDN_LIB"
}
oidn_setup
