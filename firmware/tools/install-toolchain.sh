#!/bin/sh
# Install the Debian packages named as arguments that are not installed yet
# (apt-get update first). Exit 0 when all are there afterwards; 3 when apt is
# unavailable (no apt-get, or not root), so callers can say why they skip.
missing=""
for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-toolchain: apt-get not found; install by hand:$missing" >&2
    exit 3
fi
if [ "$(id -u)" != 0 ]; then
    echo "install-toolchain: not root, cannot apt-get install:$missing" >&2
    exit 3
fi
echo "install-toolchain: apt-get install$missing" >&2
apt-get update -q >&2 || exit 1
DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing >&2
