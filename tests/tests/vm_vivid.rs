//! The camera path against a real V4L2 driver: `traxbox` capturing from the kernel's vivid
//! device inside a qemu VM.
//!
//! The test renders the simulator's default board scene (16 tags) into raw GREY and YUYV
//! frames, and `tests/vm/vivid-vm.sh` boots Debian's kernel under TCG with an initramfs that
//! holds vivid, busybox, v4l2-ctl (the feeder: it loops the frames into vivid's output node,
//! which vivid loops back to its capture node byte for byte) and the real `traxbox` binary
//! built with `--features camera`. `tests/vm/guest-test.sh` runs `traxbox doctor`, a refused
//! mode, a GREY capture during which vivid is unplugged and reloaded, and a YUYV capture.
//! Everything checked here comes from the daemon's own output: its log lines and its wire
//! packets (decoded with `trax_wire::Decoder`), compared with the simulator's ground truth.
//!
//! Skips (passes, with a printed reason) when qemu, busybox, cpio, kmod or v4l-utils are not
//! installed, or the kernel package cannot be downloaded; `TRAXBOX_VM_TEST=require` makes
//! that a failure, and `TRAXBOX_VM_TEST=skip` skips outright (for a run that does it later).
//! `TRAXBOX_VM_BIN` names a prebuilt `traxbox` (built with `--features camera`); otherwise
//! the test builds one into `<target>/vm-traxbox`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use trax_model::rotation::angle_diff_deg;
use trax_model::BoardOnTable;
use trax_sim::render::FrameTruth;
use trax_sim::scene::BOARD_AREA_MM;
use trax_wire::{LogLevel, Msg, TagState};

/// Distinct noise seeds rendered and looped by the feeder (the scene itself rests).
const RENDERED: u64 = 4;
/// Frames the main (GREY) run processes; the guest script is told the same.
const MAIN_FRAMES: usize = 150;
/// Frames the YUYV run processes.
const YUYV_FRAMES: usize = 30;
/// Planar position tolerance against the truth, mm.
const TOL_MM: f64 = 3.0;
/// Planar heading tolerance against the truth, degrees.
const TOL_DEG: f64 = 1.5;

/// Passes with a printed reason, or fails when `TRAXBOX_VM_TEST=require`.
fn skip(reason: &str) {
    if std::env::var("TRAXBOX_VM_TEST").as_deref() == Ok("require") {
        panic!("vm_vivid: cannot run ({reason}) and TRAXBOX_VM_TEST=require");
    }
    println!("vm_vivid: SKIP: {reason} (set TRAXBOX_VM_TEST=require to make this a failure)");
}

fn have(cmd: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {cmd} >/dev/null 2>&1"))
        .status()
        .is_ok_and(|s| s.success())
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target"))
}

/// The traxbox binary with camera support: `TRAXBOX_VM_BIN`, else built here. The build uses
/// its own target folder because the outer `cargo test` may hold the main one's lock.
fn traxbox_binary() -> PathBuf {
    if let Some(p) = std::env::var_os("TRAXBOX_VM_BIN") {
        let p = PathBuf::from(p);
        assert!(
            p.is_file(),
            "TRAXBOX_VM_BIN={} is not a file: build it with `cargo build -p traxbox --features camera`",
            p.display()
        );
        return p;
    }
    let dir = target_dir().join("vm-traxbox");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let started = Instant::now();
    let out = Command::new(cargo)
        .current_dir(workspace())
        .env("CARGO_TARGET_DIR", &dir)
        .args([
            "build",
            "-p",
            "traxbox",
            "--features",
            "camera",
            "--bin",
            "traxbox",
        ])
        .output()
        .expect("run cargo");
    assert!(
        out.status.success(),
        "building traxbox with --features camera failed (it needs libclang-dev):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    println!(
        "vm_vivid: traxbox built in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    dir.join("debug").join("traxbox")
}

/// Renders the frames the feeder loops; returns (GREY bytes, YUYV bytes, truth).
fn render_frames(scene: &trax_sim::Scene) -> (Vec<u8>, Vec<u8>, FrameTruth) {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut r = trax_sim::render::Renderer::new(w, h).expect("renderer");
    let mut grey = Vec::with_capacity(w * h * RENDERED as usize);
    let mut yuyv = Vec::with_capacity(2 * w * h * RENDERED as usize);
    let mut truth = FrameTruth::default();
    for k in 0..RENDERED {
        truth = r.render(scene, 1000 + k).expect("render");
        grey.extend_from_slice(r.pixels());
        // A grey picture in YUYV: the luma as rendered, neutral chroma.
        for &y in r.pixels() {
            yuyv.extend_from_slice(&[y, 0x80]);
        }
    }
    (grey, yuyv, truth)
}

/// A profile with the simulator's lens, the board roles of `Scene::board_default` and the
/// given camera mode.
fn profile(scene: &trax_sim::Scene, device: &str, size: (u32, u32), formats: &str) -> String {
    let c = &scene.camera;
    format!(
        "[camera]\ndevice = \"{device}\"\nwidth = {}\nheight = {}\nfps = 30\nformats = [{formats}]\n\
         distortion = [{}, {}, {}, {}, {}]\n\
         [camera.intrinsics]\nfx = {:?}\nfy = {:?}\ncx = {:?}\ncy = {:?}\n\
         [link]\nsink = \"stdout\"\n\
         [tags]\ntag_mm = 50.0\nboard_ul = 0\nboard_ur = 1\nboard_lr = 2\nstart = 3\n\
         track = [4, 5, 6, 7, 8, 9, 10, 11, 12]\n",
        size.0,
        size.1,
        c.dist[0],
        c.dist[1],
        c.dist[2],
        c.dist[3],
        c.dist[4],
        c.fx,
        c.fy,
        c.cx,
        c.cy
    )
}

fn decode(path: &Path) -> Vec<Msg> {
    let bytes = std::fs::read(path)
        .unwrap_or_else(|e| panic!("the daemon wrote no packets to {}: {e}", path.display()));
    let mut dec = trax_wire::Decoder::new();
    let mut msgs = Vec::new();
    for &b in &bytes {
        match dec.push(b) {
            Some(Ok(m)) => msgs.push(m),
            Some(Err(e)) => panic!("{}: undecodable packet: {e:?}", path.display()),
            None => {}
        }
    }
    msgs
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name))
        .unwrap_or_else(|e| panic!("the VM left no {name} in {}: {e}", dir.display()))
}

/// The log line that contains `needle`, or a failure that shows the whole log.
fn line_with<'a>(log: &'a str, needle: &str, what: &str) -> &'a str {
    log.lines()
        .find(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{what}: no line with {needle:?} in:\n{log}"))
}

/// Matches every tag of `truth` in each frame that has planar poses; returns
/// (frames checked, poses matched, worst mm, worst degrees). Fails on a missing tag or an ID
/// that is not on the table.
fn check_tags(
    frames: &[&trax_wire::Frame],
    truth: &FrameTruth,
    what: &str,
) -> (usize, usize, f64, f64) {
    // Board frame of `Scene::board_default`: origin at the upper-left tag (-210, 150).
    let board = BoardOnTable::centred(BOARD_AREA_MM);
    let (mut checked, mut matched, mut worst_mm, mut worst_deg) = (0, 0, 0.0f64, 0.0f64);
    for f in frames
        .iter()
        .filter(|f| f.tags.iter().any(|t| t.planar.is_some()))
    {
        checked += 1;
        for e in &f.tags {
            assert!(
                truth.tags.iter().any(|t| t.id == e.id as u16),
                "{what} frame {}: tag id {} is not on the table",
                f.seq,
                e.id
            );
        }
        // IDs 4, 5 and 6 appear twice on the board: each true tag takes the nearest entry.
        for t in &truth.tags {
            let [bx, by, bt] =
                board.to_board_pose([t.planar.x_mm, t.planar.y_mm, t.planar.theta_deg]);
            let best = f
                .tags
                .iter()
                .filter(|e| e.id as u16 == t.id && e.state == TagState::Seen)
                .filter_map(|e| e.planar.map(|p| (p.mm(), p.deg())))
                .map(|([x, y], th)| {
                    (
                        (x as f64 - bx).hypot(y as f64 - by),
                        angle_diff_deg(th as f64, bt),
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((e_mm, e_deg)) = best else {
                panic!(
                    "{what} frame {}: tag {} at ({bx:.0}, {by:.0}) mm missing",
                    f.seq, t.id
                );
            };
            assert!(
                e_mm <= TOL_MM && e_deg <= TOL_DEG,
                "{what} frame {}: tag {} at ({bx:.1}, {by:.1}) mm {bt:.1} deg is off by {e_mm:.2} mm, {e_deg:.2} deg",
                f.seq,
                t.id
            );
            worst_mm = worst_mm.max(e_mm);
            worst_deg = worst_deg.max(e_deg);
            matched += 1;
        }
    }
    (checked, matched, worst_mm, worst_deg)
}

/// The Frame messages among `msgs`, in order.
fn frames_of(msgs: &[Msg]) -> Vec<&trax_wire::Frame> {
    msgs.iter()
        .filter_map(|m| match m {
            Msg::Frame(f) => Some(f),
            _ => None,
        })
        .collect()
}

/// Largest gap between consecutive capture timestamps, seconds.
fn max_gap_s(frames: &[&trax_wire::Frame]) -> f64 {
    frames
        .windows(2)
        .map(|w| w[1].capture_us.saturating_sub(w[0].capture_us) as f64 / 1e6)
        .fold(0.0, f64::max)
}

/// Frames per second from the capture timestamps.
fn rate(frames: &[&trax_wire::Frame]) -> f64 {
    match (frames.first(), frames.last()) {
        (Some(a), Some(b)) if b.capture_us > a.capture_us => {
            (frames.len() - 1) as f64 / ((b.capture_us - a.capture_us) as f64 / 1e6)
        }
        _ => 0.0,
    }
}

#[test]
fn traxbox_captures_vivid_in_a_vm() {
    let started = Instant::now();
    if std::env::var("TRAXBOX_VM_TEST").as_deref() == Ok("skip") {
        println!("vm_vivid: SKIP: TRAXBOX_VM_TEST=skip");
        return;
    }
    for (cmd, pkg) in [
        ("qemu-system-x86_64", "qemu-system-x86"),
        ("busybox", "busybox-static"),
        ("cpio", "cpio"),
        ("depmod", "kmod"),
        ("v4l2-ctl", "v4l-utils"),
        ("dpkg-deb", "dpkg"),
    ] {
        // busybox-static installs /bin/busybox, which a PATH without /bin would miss.
        let found = have(cmd) || (cmd == "busybox" && Path::new("/bin/busybox").exists());
        if !found {
            return skip(&format!("{cmd} is not installed (apt-get install {pkg})"));
        }
    }
    let work = target_dir().join("vm-vivid");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).expect("create the VM work folder");
    let traxbox = traxbox_binary();

    let scene = trax_sim::Scene::board_default(trax_sim::Scenario::Indirect);
    let (grey, yuyv, truth) = render_frames(&scene);
    assert_eq!(truth.tags.len(), 16, "the board scene has 16 tags");
    let files = [
        ("frames.grey", grey.as_slice().to_vec()),
        ("frames.yuyv", yuyv),
        (
            "vm.toml",
            profile(&scene, "v4l:/dev/cam0", (640, 480), "\"GREY\", \"YUYV\"").into_bytes(),
        ),
        (
            "doctor.toml",
            profile(&scene, "v4l:/dev/video0", (640, 480), "\"GREY\", \"YUYV\"").into_bytes(),
        ),
        (
            "yuyv.toml",
            profile(&scene, "v4l:/dev/video0", (640, 480), "\"YUYV\"").into_bytes(),
        ),
        (
            "refuse.toml",
            profile(&scene, "v4l:/dev/video0", (1280, 720), "\"GREY\", \"YUYV\"").into_bytes(),
        ),
    ];
    let mut cmd = Command::new("bash");
    cmd.arg(workspace().join("tests/vm/vivid-vm.sh"))
        .arg("--work")
        .arg(&work)
        .arg("--traxbox")
        .arg(&traxbox)
        .env("TRAXBOX_VM_CACHE", target_dir().join("vm-cache"))
        .env("MAIN_FRAMES", MAIN_FRAMES.to_string())
        .env("YUYV_FRAMES", YUYV_FRAMES.to_string());
    for (name, bytes) in &files {
        let p = work.join(name);
        std::fs::write(&p, bytes).expect("write a VM input");
        cmd.arg("--file").arg(format!("{}:{name}", p.display()));
    }
    let vm_started = Instant::now();
    let out = cmd.output().expect("run tests/vm/vivid-vm.sh");
    let vm_secs = vm_started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    print!("{stdout}");
    if out.status.code() == Some(77) {
        let reason = stdout
            .lines()
            .find_map(|l| l.strip_prefix("SKIP: "))
            .unwrap_or("a prerequisite is missing");
        return skip(reason);
    }
    let res = work.join("out");
    assert!(
        out.status.success(),
        "the VM run failed ({}):\n{stderr}\nguest log:\n{}",
        out.status,
        std::fs::read_to_string(res.join("guest.log")).unwrap_or_default()
    );
    println!("vm_vivid: VM boot, scenario and power-off took {vm_secs:.1} s");

    // --- doctor lists vivid's capture node and its formats ---------------------------
    let doctor = read(&res, "doctor.txt");
    assert!(
        !doctor.contains("no camera support"),
        "{} was built without camera support: build it with `cargo build -p traxbox --features camera`",
        traxbox.display()
    );
    let cam = line_with(&doctor, "/dev/video0", "traxbox doctor");
    assert!(
        cam.contains("vivid"),
        "doctor names the card: {cam}\n{doctor}"
    );
    assert_eq!(
        read(&res, "doctor.rc").trim(),
        "0",
        "doctor found problems:\n{doctor}"
    );
    for f in ["GREY", "YUYV"] {
        let l = line_with(&doctor, &format!("{f} ("), "traxbox doctor formats");
        // vivid sizes its capture freely (a stepwise range), which must include 640x480.
        assert!(l.contains("16x16..16384x"), "doctor's {f} sizes: {l}");
    }
    let delivers = line_with(&doctor, "delivers", "traxbox doctor check");
    assert!(delivers.contains("640x480 GREY"), "{delivers}");
    println!("vm_vivid: doctor: {}", cam.trim());
    println!("vm_vivid: doctor: {}", delivers.trim());

    // --- a refused mode: the daemon tries each format, says what it got, and stops ----
    let refuse = read(&res, "refuse.err");
    assert_ne!(
        read(&res, "refuse.rc").trim(),
        "0",
        "1280x720 must be refused:\n{refuse}"
    );
    let why = line_with(&refuse, "does not offer 1280x720", "refused mode");
    assert!(
        why.contains("640x480 GREY") && why.contains("640x480 YUYV"),
        "the daemon names what the driver answered for each format: {why}"
    );
    println!("vm_vivid: refused: {}", why.trim());

    // --- main run: GREY, continuous frames, unplug and reload ---------------------------
    let events = read(&res, "events.txt");
    for e in ["vivid unloaded", "vivid reloaded"] {
        assert!(
            events.contains(e),
            "the guest's timeline lacks {e:?}:\n{events}"
        );
    }
    let main_err = read(&res, "main.err");
    assert_eq!(
        read(&res, "main.rc").trim(),
        "0",
        "main run failed:\n{main_err}"
    );
    let granted = line_with(&main_err, "granted", "main run");
    assert!(
        granted.contains("640x480 GREY") && granted.contains("640 bytes per line"),
        "negotiated format: {granted}"
    );
    println!("vm_vivid: negotiated: {}", granted.trim());
    let back = line_with(&main_err, "is back", "main run reconnect");
    println!("vm_vivid: reconnect: {}", back.trim());
    let msgs = decode(&res.join("main.bin"));
    let hello = msgs.iter().find_map(|m| match m {
        Msg::Hello(h) => Some(h),
        _ => None,
    });
    let hello = hello.expect("a Hello packet");
    assert_eq!((hello.width, hello.height), (640, 480));
    assert!(
        (hello.fx - scene.camera.fx as f32).abs() < 0.01,
        "Hello fx {}",
        hello.fx
    );
    // The unplug shows in the stream as the daemon's warning between two runs of frames.
    let gone = msgs
        .iter()
        .position(|m| matches!(m, Msg::Log(l) if l.level == LogLevel::Warn && l.text.contains("/dev/cam0")))
        .unwrap_or_else(|| panic!("no Log packet about the unplugged camera; log:\n{main_err}"));
    if let Msg::Log(l) = &msgs[gone] {
        println!("vm_vivid: unplug reported: {}", l.text);
    }
    let before = frames_of(&msgs[..gone]);
    let after = frames_of(&msgs[gone..]);
    let all = frames_of(&msgs);
    println!(
        "vm_vivid: main run: {} frames ({} before the unplug at {:.1} fps, {} after at {:.1} fps), largest gap {:.2} s before, {:.2} s after",
        all.len(),
        before.len(),
        rate(&before),
        after.len(),
        rate(&after),
        max_gap_s(&before),
        max_gap_s(&after)
    );
    let outage = match (before.last(), after.first()) {
        (Some(a), Some(b)) => b.capture_us.saturating_sub(a.capture_us) as f64 / 1e6,
        _ => 0.0,
    };
    let retries = main_err
        .lines()
        .filter(|l| l.contains("retrying in"))
        .count();
    println!(
        "vm_vivid: unplugged for {outage:.2} s of capture time; the daemon retried {retries} times"
    );
    assert!(
        retries >= 1,
        "the daemon never retried while vivid was unloaded:\n{main_err}"
    );
    assert!(
        all.len() >= MAIN_FRAMES * 95 / 100,
        "only {} of {MAIN_FRAMES} frames arrived",
        all.len()
    );
    assert!(
        before.len() >= 20 && after.len() >= 20,
        "frames around the unplug: {} before, {} after",
        before.len(),
        after.len()
    );
    for part in [&before, &after] {
        assert!(
            part.windows(2)
                .all(|w| w[1].capture_us > w[0].capture_us && w[1].seq == w[0].seq.wrapping_add(1)),
            "frames must come in order with rising capture timestamps"
        );
        assert!(
            max_gap_s(part) < 1.0,
            "a gap of {:.2} s while streaming",
            max_gap_s(part)
        );
    }
    let (checked, matched, mm, deg) = check_tags(&all, &truth, "GREY");
    println!(
        "vm_vivid: GREY: {checked} frames with planar poses, {matched} tag poses matched (16 IDs: {:?}), worst {mm:.2} mm, {deg:.2} deg",
        {
            let mut ids: Vec<u16> = truth.tags.iter().map(|t| t.id).collect();
            ids.sort();
            ids
        }
    );
    assert!(
        checked >= all.len() * 9 / 10,
        "only {checked} of {} frames had planar poses",
        all.len()
    );
    assert!(
        matched >= 16 * checked,
        "{matched} poses for {checked} frames"
    );

    // --- YUYV run -----------------------------------------------------------------------
    let yuyv_err = read(&res, "yuyv.err");
    assert_eq!(
        read(&res, "yuyv.rc").trim(),
        "0",
        "YUYV run failed:\n{yuyv_err}"
    );
    let granted = line_with(&yuyv_err, "granted", "YUYV run");
    assert!(
        granted.contains("640x480 YUYV") && granted.contains("1280 bytes per line"),
        "negotiated format: {granted}"
    );
    println!("vm_vivid: negotiated: {}", granted.trim());
    let msgs = decode(&res.join("yuyv.bin"));
    let frames = frames_of(&msgs);
    assert!(
        frames.len() >= YUYV_FRAMES * 95 / 100,
        "only {} YUYV frames",
        frames.len()
    );
    let (checked, matched, mm, deg) = check_tags(&frames, &truth, "YUYV");
    println!("vm_vivid: YUYV: {} frames, {checked} with planar poses, {matched} tag poses matched, worst {mm:.2} mm, {deg:.2} deg", frames.len());
    assert!(checked >= frames.len() * 9 / 10 && matched >= 16 * checked);
    println!(
        "vm_vivid: whole test {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
