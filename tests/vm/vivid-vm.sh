#!/bin/bash
# Boots Debian's kernel with the vivid V4L2 test driver in qemu (TCG) and runs a guest script.
#
# The initramfs holds busybox, the media and virtio modules from the Debian kernel package,
# v4l2-ctl, the traxbox binary (with its shared libraries when it is not static) and the files
# given with --file. The guest script runs as PID 1's child with /out as its results folder;
# /out is written as a tar archive to a raw virtio disk and unpacked into WORK/out here.
#
# Usage: tests/vm/vivid-vm.sh --work DIR --traxbox BIN [--guest SCRIPT] [--file SRC:NAME]...
#   --work DIR     scratch folder (initramfs tree, disk image, console log, out/)
#   --traxbox BIN  the traxbox binary, built with `--features camera`
#   --guest FILE   the script the VM runs (default: tests/vm/guest-test.sh beside this file)
#   --file SRC:NAME  copy SRC into the initramfs as /data/NAME (frames, profiles)
# Environment:
#   TRAXBOX_VM_CACHE  where the kernel package is downloaded and unpacked
#                     (default: WORK/../vm-cache); kept between runs
#   TRAXBOX_VM_TIMEOUT  seconds before qemu is killed (default 150)
# Exit status: 0 when the VM ran and the guest script exited 0; 77 (after a line starting
# with "SKIP:") when a prerequisite is missing; anything else is a failure.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
work=""
traxbox=""
guest="$here/guest-test.sh"
files=()
while [ $# -gt 0 ]; do
    case "$1" in
        --work) work=$2; shift 2 ;;
        --traxbox) traxbox=$2; shift 2 ;;
        --guest) guest=$2; shift 2 ;;
        --file) files+=("$2"); shift 2 ;;
        *) echo "vivid-vm: unknown argument $1 (see the usage at the top of $0)" >&2; exit 2 ;;
    esac
done
if [ -z "$work" ] || [ -z "$traxbox" ]; then
    echo "vivid-vm: --work DIR and --traxbox BIN are required" >&2
    exit 2
fi

skip() {
    echo "SKIP: $*"
    exit 77
}

# --- prerequisites -----------------------------------------------------------------------
for tool in qemu-system-x86_64:qemu-system-x86 cpio:cpio gzip:gzip depmod:kmod \
    modprobe:kmod dpkg-deb:dpkg v4l2-ctl:v4l-utils ldd:libc-bin tar:tar; do
    cmd=${tool%%:*}
    pkg=${tool#*:}
    command -v "$cmd" >/dev/null 2>&1 || skip "$cmd not found: apt-get install $pkg"
done
busybox=""
for b in /bin/busybox /usr/bin/busybox; do
    [ -x "$b" ] && busybox=$b && break
done
[ -n "$busybox" ] || skip "busybox not found: apt-get install busybox-static"
[ -x "$traxbox" ] || { echo "vivid-vm: $traxbox is not an executable" >&2; exit 2; }
[ -f "$guest" ] || { echo "vivid-vm: guest script $guest not found" >&2; exit 2; }

mkdir -p "$work"
work=$(cd "$work" && pwd)
cache=${TRAXBOX_VM_CACHE:-$work/../vm-cache}
mkdir -p "$cache"
cache=$(cd "$cache" && pwd)

# --- the kernel --------------------------------------------------------------------------
# The version linux-image-amd64 points at; a package already in the cache is reused.
deb=$(ls "$cache"/linux-image-*-amd64_*.deb 2>/dev/null | grep -v unsigned | sort -V | tail -1 || true)
if [ -z "$deb" ]; then
    pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ {print $2; exit}')
    [ -n "$pkg" ] || skip "apt-cache knows no linux-image-amd64 (run apt-get update, or put a linux-image-*-amd64 .deb into $cache)"
    (cd "$cache" && apt-get download "$pkg" >"$cache/download.log" 2>&1) ||
        skip "cannot download $pkg ($(tail -1 "$cache/download.log")); put the .deb into $cache"
    deb=$(ls "$cache"/linux-image-*-amd64_*.deb | sort -V | tail -1)
fi
kroot="$cache/$(basename "$deb" .deb)"
if [ ! -f "$kroot/.unpacked" ]; then
    rm -rf "$kroot"
    mkdir -p "$kroot"
    dpkg-deb -x "$deb" "$kroot"
    kver=$(ls "$kroot/lib/modules" | head -1)
    depmod -b "$kroot" "$kver"
    touch "$kroot/.unpacked"
fi
kver=$(ls "$kroot/lib/modules" | head -1)
vmlinuz="$kroot/boot/vmlinuz-$kver"
[ -f "$vmlinuz" ] || { echo "vivid-vm: no vmlinuz in $deb" >&2; exit 1; }

# --- the initramfs -----------------------------------------------------------------------
root="$work/root"
rm -rf "$root" "$work/out"
mkdir -p "$root"/{bin,lib/vm-modules,data,out,proc,sys,dev,tmp,etc}

# Modules in load order (from modprobe's dependency resolution); listed for /init.
: >"$root/lib/vm-modules/order"
for m in virtio_pci virtio_blk vivid; do
    modprobe -d "$kroot" -S "$kver" --show-depends "$m" | awk '$1 == "insmod" {print $2}'
done | awk '!seen[$0]++' | while read -r ko; do
    name=$(basename "$ko")
    case "$name" in
        *.ko.xz) xz -dc "$ko" >"$root/lib/vm-modules/${name%.xz}"; name=${name%.xz} ;;
        *.ko.zst) zstd -qdc "$ko" >"$root/lib/vm-modules/${name%.zst}"; name=${name%.zst} ;;
        *) cp "$ko" "$root/lib/vm-modules/$name" ;;
    esac
    echo "$name" >>"$root/lib/vm-modules/order"
done
grep -q '^vivid.ko$' "$root/lib/vm-modules/order" || { echo "vivid-vm: vivid.ko not in $deb" >&2; exit 1; }

# Copies a program and the shared libraries ldd names (at the same paths) into the tree.
install_with_libs() {
    local src=$1 dst=$2
    cp "$src" "$root$dst"
    chmod 755 "$root$dst"
    # A static binary has no libraries (ldd then fails; that is fine).
    { ldd "$src" 2>/dev/null || true; } | { grep -o '/[^ ]*' || true; } | while read -r lib; do
        [ -f "$lib" ] || continue
        mkdir -p "$root$(dirname "$lib")"
        cp -L "$lib" "$root$lib"
    done
}
install_with_libs "$busybox" /bin/busybox
install_with_libs "$traxbox" /bin/traxbox
# Debug info is most of a dev build's size; without it the initramfs packs and boots faster.
if command -v strip >/dev/null 2>&1; then
    strip --strip-debug "$root/bin/traxbox"
fi
install_with_libs "$(command -v v4l2-ctl)" /bin/v4l2-ctl
cp "$here/init" "$root/init"
cp "$guest" "$root/guest.sh"
chmod 755 "$root/init" "$root/guest.sh"
for f in "${files[@]}"; do
    cp "${f%%:*}" "$root/data/${f#*:}"
done
(cd "$root" && find . | cpio -o -H newc --quiet) | gzip -1 >"$work/initrd.gz"

# --- boot --------------------------------------------------------------------------------
disk="$work/disk.img"
rm -f "$disk"
truncate -s 64M "$disk"
console="$work/console.log"
timeout=${TRAXBOX_VM_TIMEOUT:-150}
echo "vivid-vm: booting $kver ($(du -k "$work/initrd.gz" | cut -f1) KiB initramfs), timeout ${timeout}s"
set +e
timeout "$timeout" qemu-system-x86_64 -accel tcg -m 1024 -smp 1 -nographic -no-reboot \
    -kernel "$vmlinuz" -initrd "$work/initrd.gz" \
    -append "console=ttyS0 quiet loglevel=3 panic=-1" \
    -drive "file=$disk,format=raw,if=virtio" </dev/null >"$console" 2>&1
qrc=$?
set -e
if [ $qrc -eq 124 ]; then
    echo "vivid-vm: qemu did not finish within ${timeout}s; console: $console" >&2
    tail -20 "$console" >&2
    exit 1
fi
if [ $qrc -ne 0 ]; then
    echo "vivid-vm: qemu failed (status $qrc); console: $console" >&2
    tail -20 "$console" >&2
    exit 1
fi
mkdir -p "$work/out"
if ! tar -xf "$disk" -C "$work/out" 2>/dev/null; then
    echo "vivid-vm: the VM wrote no results (the guest did not finish); console: $console" >&2
    tail -20 "$console" >&2
    exit 1
fi
grc=$(cat "$work/out/guest.rc" 2>/dev/null || echo missing)
echo "vivid-vm: guest script finished with status $grc; results in $work/out"
[ "$grc" = 0 ]
