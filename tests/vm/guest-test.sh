#!/bin/sh
# The vivid VM's test scenario (runs inside the VM as /guest.sh; results go to /out).
#
# Inputs in /data (written by tests/tests/vm_vivid.rs): frames.grey and frames.yuyv (raw
# 640x480 simulator frames, looped by the feeder), vm.toml (GREY then YUYV, the simulator's
# lens), yuyv.toml (YUYV only), refuse.toml (asks 1280x720, which vivid refuses here).
# Phases, each writing its files to /out:
#   doctor   `traxbox doctor` with vivid loaded: doctor.txt
#   refuse   a mode the driver refuses: refuse.err, refuse.rc
#   main     GREY capture through /dev/cam0 with vivid unplugged and reloaded mid-stream:
#            main.bin (packets), main.err (log), main.rc, events.txt (guest timeline)
#   yuyv     YUYV capture: yuyv.bin, yuyv.err, yuyv.rc
# The feeder is v4l2-ctl streaming the raw frames into vivid's output node (/dev/video1),
# which vivid loops back to its capture node (/dev/video0) byte for byte.
set -u
M=/lib/vm-modules
D=/data
O=/out
VIVID="n_devs=1 node_types=0x101 num_inputs=1 input_types=0x3 num_outputs=1 output_types=0x1"
MAIN_FRAMES=${MAIN_FRAMES:-150}
# The unplug comes after about a third of the main run: a frame packet of the 16-tag board
# is about 210 bytes, and the daemon's writer flushes each batch to the file at once.
UNPLUG_BYTES=${UNPLUG_BYTES:-$((MAIN_FRAMES * 70))}
YUYV_FRAMES=${YUYV_FRAMES:-30}
FEED=""
t0=$(cut -d' ' -f1 /proc/uptime)

event() {
    echo "$(cut -d' ' -f1 /proc/uptime) $*" >>$O/events.txt
    echo "guest: $*"
}

load_vivid() {
    insmod $M/vivid.ko $VIVID || { event "insmod vivid failed"; exit 1; }
}

# Same DV timings (640x480p59.94), size, fourcc and field on both nodes, loop on, no OSD
# text: the capture node then returns the output node's frames unchanged.
setup() {
    v4l2-ctl -d /dev/video0 --set-dv-bt-timings index=0 \
        -v width=640,height=480,pixelformat="$1" -c loop_video=1,osd_text_mode=2 >/dev/null ||
        { event "capture setup failed"; exit 1; }
    v4l2-ctl -d /dev/video1 --set-dv-bt-timings index=0 \
        -x width=640,height=480,pixelformat="$1" >/dev/null ||
        { event "output setup failed"; exit 1; }
}

feed_start() {
    v4l2-ctl -d /dev/video1 --stream-out-mmap=3 --stream-from="$1" --stream-loop \
        >/dev/null 2>>$O/feeder.log &
    FEED=$!
}

feed_stop() {
    [ -n "$FEED" ] || return 0
    kill "$FEED" 2>/dev/null
    wait "$FEED" 2>/dev/null
    FEED=""
}

# Waits (up to $2 s) until the file $1 holds at least $3 bytes.
wait_bytes() {
    i=0
    while [ $i -lt $(($2 * 10)) ]; do
        n=$(wc -c <"$1" 2>/dev/null)
        [ "${n:-0}" -ge "$3" ] && return 0
        sleep 0.1
        i=$((i + 1))
    done
    return 1
}

for m in $(cat $M/order); do
    case "$m" in
        virtio*.ko | vivid.ko) ;;
        *) insmod $M/$m || { event "insmod $m failed"; exit 1; } ;;
    esac
done
load_vivid
setup GREY
event "vivid loaded"

# --- doctor ---------------------------------------------------------------------------
traxbox doctor --profile $D/doctor.toml >$O/doctor.txt 2>&1
echo $? >$O/doctor.rc
event "doctor done"

# --- refused mode -----------------------------------------------------------------------
# Without cropping, composing and scaling vivid's capture size is the DV timings' size: the
# 1280x720 the profile asks for is refused and the driver answers 640x480.
v4l2-ctl -d /dev/video0 -c enable_capture_cropping=0,enable_capture_composing=0,enable_capture_scaler=0
traxbox run --profile $D/refuse.toml --source v4l:/dev/video0 --sink file:$O/refuse.bin \
    --frames 5 >/dev/null 2>$O/refuse.err
echo $? >$O/refuse.rc
event "refuse done"

# --- main run: GREY, unplugged and reloaded mid-stream ----------------------------------
setup GREY
feed_start $D/frames.grey
# /dev/cam0 plays the part of udev's stable /dev/v4l/by-id link: it exists only while the
# device is loaded and set up, so the daemon never opens a half-configured device.
ln -sf video0 /dev/cam0
event "main start"
traxbox run --profile $D/vm.toml --source v4l:/dev/cam0 --sink file:$O/main.bin \
    --frames "$MAIN_FRAMES" --stats --log-level debug >/dev/null 2>$O/main.err &
DAEMON=$!
if wait_bytes $O/main.bin 60 "$UNPLUG_BYTES"; then
    event "unplug after $(wc -c <$O/main.bin) packet bytes"
    rm -f /dev/cam0
    # vivid's disconnect button does what a USB unplug does: the nodes stop answering
    # (ENODEV) while open files keep the module pinned; rmmod succeeds once both the
    # daemon and the feeder have closed their files.
    v4l2-ctl -d /dev/video0 -c disconnect=1
    feed_stop
    i=0
    until rmmod vivid 2>/dev/null; do
        i=$((i + 1))
        [ $i -lt 100 ] || { event "rmmod vivid still refused after 10 s"; break; }
        sleep 0.1
    done
    [ -e /dev/video0 ] && event "video0 still present after rmmod" || event "vivid unloaded"
    sleep 2
    load_vivid
    setup GREY
    feed_start $D/frames.grey
    ln -sf video0 /dev/cam0
    event "vivid reloaded"
else
    event "the daemon wrote fewer than $UNPLUG_BYTES packet bytes in 60 s"
fi
wait $DAEMON
echo $? >$O/main.rc
event "main done"
feed_stop

# --- YUYV ----------------------------------------------------------------------------
setup YUYV
feed_start $D/frames.yuyv
traxbox run --profile $D/yuyv.toml --source v4l:/dev/video0 --sink file:$O/yuyv.bin \
    --frames "$YUYV_FRAMES" --stats >/dev/null 2>$O/yuyv.err
echo $? >$O/yuyv.rc
feed_stop
event "yuyv done"
echo "guest: started at ${t0}s uptime"
exit 0
