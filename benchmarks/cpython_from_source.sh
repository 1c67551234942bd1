#!/usr/bin/env bash
# A CPython of another version than this machine's, with pip, built from source: what
# benchmarks/offline_wheels.sh needs to build wheels for a GPU machine whose Python this machine lacks
# (e.g. Ubuntu 24.04's 3.12.3 where Debian 12 has 3.11).
#
#   bash benchmarks/cpython_from_source.sh 3.12.3 /opt/py312     # ~3 min on 2 cores
#
# The source is the release tarball, from python.org, else from Ubuntu's archive (the same bytes,
# renamed), checked against the sha256 below; the build needs gcc, make and the -dev packages of
# zlib, openssl, libffi, bzip2 and xz (apt-get install zlib1g-dev libssl-dev libffi-dev libbz2-dev liblzma-dev).
set -euo pipefail
if [ $# -ne 2 ]; then
    sed -n 2,10p "$0" >&2
    exit 2
fi
version=$1
prefix=$2
declare -A SHA256=([3.12.3]=56bfef1fdfc1221ce6720e43a661e3eb41785dd914ce99698d8c7896af4bdaa1)
sha=${SHA256[$version]:-}
[ -n "$sha" ] || { echo "no checksum recorded for CPython $version: add it to SHA256 in $0" >&2; exit 2; }
xy=${version%.*}
if [ -x "$prefix/bin/python$xy" ] && "$prefix/bin/python$xy" -m pip --version >/dev/null 2>&1; then
    echo "$prefix/bin/python$xy is there"
    exit 0
fi
build=$(mktemp -d)
trap 'rm -rf "$build"' EXIT
tarball=$build/Python-$version.tar.xz
curl -fsS -m 300 -o "$tarball" "https://www.python.org/ftp/python/$version/Python-$version.tar.xz" 2>/dev/null || {
    echo "python.org not reached: the same tarball from Ubuntu's archive" >&2
    curl -fsS -m 300 -o "$tarball" "http://archive.ubuntu.com/ubuntu/pool/main/p/python$xy/python${xy}_$version.orig.tar.xz"
}
echo "$sha  $tarball" | sha256sum -c --quiet
tar -xf "$tarball" -C "$build"
(cd "$build/Python-$version" && ./configure -q --prefix="$prefix" --without-ensurepip &&
    make -s -j"$(nproc)" && make -s altinstall) >"$build/build.log" 2>&1 || { tail -30 "$build/build.log" >&2; exit 1; }
python3 -m pip download -q --no-deps -d "$build/pip" pip
"$prefix/bin/python$xy" "$(echo "$build"/pip/pip-*.whl)/pip" install -q pip
"$prefix/bin/python$xy" -m pip --version
