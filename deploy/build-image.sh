#!/usr/bin/env bash
# Builds the image of deploy/kubernetes/*.yaml from deploy/Containerfile, without pulling from
# any image registry: FROM scratch with the release binary, the shared libraries `ldd` lists
# for it (the dynamic loader among them), the host's CA certificates, /tmp and graphs/.
#
#   cargo build --release -p specgraph-cli --features remote
#   deploy/build-image.sh [TAG]          # TAG defaults to specgraph:latest
#
# SPECGRAPH_BIN: the binary to put in (default target/release/specgraph). Needs podman
# (`apt-get install podman`), strip (binutils) and ca-certificates. Prints the image's tag.
set -euo pipefail
cd "$(dirname "$0")/.."
tag="${1:-specgraph:latest}"
bin="${SPECGRAPH_BIN:-target/release/specgraph}"
certs=/etc/ssl/certs/ca-certificates.crt
[ -x "$bin" ] || { echo "build-image: $bin not found (cargo build --release -p specgraph-cli --features remote)" >&2; exit 1; }
[ -s "$certs" ] || { echo "build-image: $certs missing (apt-get install ca-certificates)" >&2; exit 1; }
command -v podman >/dev/null || { echo "build-image: podman not found (apt-get install podman)" >&2; exit 1; }

ctx=$(mktemp -d /tmp/specgraph-image.XXXXXX)
trap 'rm -rf "$ctx"' EXIT
root="$ctx/rootfs"
mkdir -p "$root/usr/local/bin" "$root/etc/ssl/certs" "$root/project" "$root/tmp"
chmod 1777 "$root/tmp"
# Debug info off (122 MB → 22 MB); the symbols stay, for backtraces.
strip --strip-debug -o "$root/usr/local/bin/specgraph" "$bin"
# Every library ldd resolves, at the path the binary asks for (the loader's is absolute in the
# ELF header; the others are found in the loader's default directories), symlinks followed.
libs=$(ldd "$bin" | awk '$2 == "=>" && $3 ~ /^\// {print $3} $1 ~ /^\// {print $1}')
if ldd "$bin" | grep -q "not found"; then
    echo "build-image: a library of $bin is missing:" >&2
    ldd "$bin" >&2
    exit 1
fi
for lib in $libs; do
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib"
done
cp -L "$certs" "$root/etc/ssl/certs/ca-certificates.crt"
printf 'hosts: files dns\n' >"$root/etc/nsswitch.conf"
# The shipped graphs and their data, without what runs leave beside them.
tar -C . --exclude=out --exclude=.specgraph-cache --exclude='*.tmp' -cf - graphs |
    tar -C "$root/project" -xf -
cp deploy/Containerfile "$ctx/Containerfile"
podman build --quiet -f "$ctx/Containerfile" -t "$tag" "$ctx" >/dev/null
echo "$tag"
