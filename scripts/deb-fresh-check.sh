#!/usr/bin/env bash
# On demand, as root, with Debian's mirror reachable: issue 18's "done when" on a fresh Debian 12.
#   1. `cpack -G DEB` in the build folder (default build/, made by scripts/build.sh),
#   2. a fresh Debian 12 root (`debootstrap --variant=minbase bookworm`, nothing of this machine's),
#   3. `apt-get install ./pmon_*.deb` inside it (apt pulls the Depends from the mirror),
#   4. `cd / && pmon --version && pmon demo --trials 1` inside it, which must reach the goal.
# Usage: scripts/deb-fresh-check.sh [BUILD_DIR] [ROOT_DIR]   (ROOT_DIR default: a new mktemp folder,
# removed at the end). About 5 minutes, most of it debootstrap and apt. Not in CI: it needs the
# network for debootstrap; the suite's deb_smoke checks the same package unpacked with dpkg-deb.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
keep_root="${2:-}"
root="${2:-$(mktemp -d /tmp/pmon-fresh-XXXXXX)}"
chmod 755 "$root"  # apt downloads as _apt
mirror="${PMON_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
[ "$(id -u)" -eq 0 ] || { echo "deb-fresh-check: run as root (debootstrap, chroot)" >&2; exit 2; }
[ -f "$build/CPackConfig.cmake" ] || { echo "deb-fresh-check: $build has no CPackConfig.cmake (scripts/build.sh first)" >&2; exit 2; }
command -v debootstrap >/dev/null || { apt-get update -qq && apt-get install -y -qq debootstrap; }

out="$(mktemp -d /tmp/pmon-deb-XXXXXX)"
cleanup() {
  umount "$root/proc" "$root/dev" 2>/dev/null || true
  [ -n "$keep_root" ] || rm -rf "$root"
  rm -rf "$out"
}
trap cleanup EXIT
echo "deb-fresh-check: cpack -G DEB ($build)"
(cd "$build" && cpack -G DEB -B "$out" >/dev/null)
deb="$(ls "$out"/pmon_*.deb)"
echo "deb-fresh-check: debootstrap bookworm into $root"
debootstrap --variant=minbase bookworm "$root" "$mirror" >/dev/null
cp "$deb" "$root/tmp/"
mount -t proc proc "$root/proc"
mount --bind /dev "$root/dev"
echo "deb-fresh-check: apt-get install ./$(basename "$deb")"
chroot "$root" /bin/bash -c "export DEBIAN_FRONTEND=noninteractive; apt-get update -qq &&
  apt-get install -y -qq /tmp/$(basename "$deb") >/dev/null"
echo "deb-fresh-check: pmon demo --trials 1, from /"
chroot "$root" /bin/bash -c 'cd / && pmon --version && pmon demo --trials 1 --quiet --out /tmp/demo' |
  tee "$out/demo.txt"
grep -q "reached the goal[^0-9]*[0-9]* (nominal 1/1" "$out/demo.txt"
echo "deb-fresh-check: ok"
