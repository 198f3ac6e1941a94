//! Runs the `traxbox` binary: user mistakes end in one line with a cause and a fix, and a
//! simulated run writes the bytes the link budget allows. Built without the `sim` feature
//! (`cargo test -p traxbox --no-default-features --test cli`), the commands that need the
//! simulator name the feature and the others still work.

use std::process::{Command, Output};

fn traxbox(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_traxbox"))
        .args(args)
        .output()
        .expect("the test binary runs")
}

/// Asserts a failure whose stderr is exactly one `traxbox: error:` line containing `want`.
fn fails_with(args: &[&str], want: &[&str]) {
    let out = traxbox(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded: {err}");
    let errors: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("traxbox: error:"))
        .collect();
    assert_eq!(errors.len(), 1, "{args:?}: {err}");
    for w in want {
        assert!(
            errors[0].contains(w),
            "{args:?}: {:?} lacks {w:?}",
            errors[0]
        );
    }
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("traxbox-cli-{}-{name}", std::process::id()))
}

#[test]
fn bad_source_and_sink_syntax() {
    fails_with(
        &["run", "--source", "webcam0", "--sink", "stdout"],
        &["\"webcam0\" is not a known source", "v4l:/dev/videoN"],
    );
    fails_with(
        &["run", "--source", "sim", "--sink", "usb:0"],
        &[
            "\"usb:0\" is not a known sink",
            "serial:/dev/ttyX",
            "tcp:ADDRESS:PORT",
        ],
    );
    fails_with(
        &["run", "--source", "sim", "--sink", "tcp:9000"],
        &["\"tcp:9000\" names no port", "tcp:0.0.0.0:7319"],
    );
    fails_with(
        &["run", "--source", "sim", "--sink", "tcp:0.0.0.0:70000"],
        &["port \"70000\"", "from 0 to 65535"],
    );
    #[cfg(feature = "sim")]
    fails_with(
        &[
            "run",
            "--source",
            "sim:disco",
            "--sink",
            "stdout",
            "--frames",
            "1",
        ],
        &["unknown scenario \"disco\"", "indirect"],
    );
}

#[test]
fn wrong_baud_rate_lists_the_good_ones() {
    fails_with(
        &[
            "run",
            "--source",
            "sim",
            "--sink",
            "serial:/dev/ttyS0@12345",
        ],
        &["12345 baud", "921600"],
    );
}

#[cfg(feature = "sim")]
#[test]
fn missing_serial_port_says_how_to_get_one() {
    fails_with(
        &["run", "--source", "sim", "--sink", "serial:/dev/ttyNOSUCH0"],
        &["/dev/ttyNOSUCH0 does not exist", "g_serial"],
    );
}

#[test]
fn missing_camera_is_explained() {
    #[cfg(not(feature = "camera"))]
    fails_with(
        &["run", "--source", "v4l:/dev/video9", "--sink", "stdout"],
        &["needs camera support", "--features camera", "libclang-dev"],
    );
    #[cfg(feature = "camera")]
    fails_with(
        &["run", "--source", "v4l:/dev/video97", "--sink", "stdout"],
        &["no camera at /dev/video97", "traxbox doctor"],
    );
}

#[test]
fn bad_profiles_name_file_and_key() {
    let p = tmp("bad.toml");
    std::fs::write(&p, "[camera]\nwidth = 0\n").unwrap();
    let ps = p.to_str().unwrap();
    fails_with(
        &[
            "run",
            "--profile",
            ps,
            "--source",
            "sim",
            "--sink",
            "stdout",
        ],
        &[ps, "camera.width = 0", "16..=8192"],
    );
    std::fs::write(&p, "[link]\nbuad = 9600\n").unwrap();
    fails_with(
        &[
            "run",
            "--profile",
            ps,
            "--source",
            "sim",
            "--sink",
            "stdout",
        ],
        &[":2:1:", "unknown field `buad`"],
    );
    std::fs::write(&p, "[tags]\ntrack = [4, 99]\n").unwrap();
    fails_with(
        &[
            "run",
            "--profile",
            ps,
            "--source",
            "sim",
            "--sink",
            "stdout",
        ],
        &["tags.track names tag 99", "0..=12"],
    );
    fails_with(
        &[
            "run",
            "--profile",
            "/nonexistent.toml",
            "--source",
            "sim",
            "--sink",
            "stdout",
        ],
        &["/nonexistent.toml: cannot read the profile"],
    );
    let _ = std::fs::remove_file(&p);
}

#[test]
fn profile_sink_error_says_where_it_came_from() {
    let p = tmp("sink.toml");
    std::fs::write(&p, "[link]\nsink = \"usb\"\n").unwrap();
    fails_with(
        &["run", "--profile", p.to_str().unwrap(), "--source", "sim"],
        &["\"usb\" is not a known sink", "from link.sink in"],
    );
    let _ = std::fs::remove_file(&p);
}

#[cfg(feature = "sim")]
#[test]
fn a_tcp_port_in_use_names_the_owner_check() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    fails_with(
        &[
            "run",
            "--source",
            "sim",
            "--frames",
            "1",
            "--sink",
            &format!("tcp:127.0.0.1:{port}"),
        ],
        &["the port is in use", &format!("sport = :{port}")],
    );
}

#[cfg(feature = "sim")]
#[test]
fn sim_90_frames_fit_the_link_budget() {
    let p = tmp("90.bin");
    let out = traxbox(&[
        "run",
        "--source",
        "sim",
        "--frames",
        "90",
        "--sink",
        &format!("file:{}", p.display()),
        "--stats",
        "--log-level",
        "warn",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let bytes = std::fs::read(&p).unwrap();
    let _ = std::fs::remove_file(&p);
    // Every packet ends in the 0x00 delimiter: Hello + 90 frames + at least one Stats.
    let packets = bytes.iter().filter(|&&b| b == 0).count();
    assert!(packets >= 92, "{packets} packets");
    assert!(
        bytes.len() <= 250 * 90,
        "{} bytes for 90 frames",
        bytes.len()
    );
    let summary = err
        .lines()
        .find(|l| l.starts_with("traxbox: summary: 90 frames"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        summary.contains(&format!("{} bytes", bytes.len())),
        "{summary}"
    );
    // The preview counters are reported, in the summary and in each period's line (a file
    // sink takes no requests, so there are none to drop).
    assert!(
        summary.contains("previews: 0 packets dropped, 0 abandoned (the link was full)"),
        "{summary}"
    );
    assert!(
        err.lines()
            .filter(|l| l.starts_with("traxbox: stats:"))
            .all(|l| l.contains("previews: 0 packets dropped, 0 abandoned")),
        "{err}"
    );
    eprintln!(
        "{} bytes for 90 frames ({:.1} per frame)",
        bytes.len(),
        bytes.len() as f64 / 90.0
    );
}

#[cfg(feature = "sim")]
#[test]
fn doctor_passes_on_the_sim_profile_and_fails_with_fixes_otherwise() {
    let sim = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../board-config/profiles/sim.toml"
    );
    let out = traxbox(&["doctor", "--profile", sim]);
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{so}");
    assert!(so.contains("all checks passed"), "{so}");
    let p = tmp("doc.toml");
    std::fs::write(
        &p,
        "[link]\nsink = \"serial:/dev/ttyNOSUCH1\"\n[camera]\ndevice = \"sim\"\n",
    )
    .unwrap();
    let out = traxbox(&["doctor", "--profile", p.to_str().unwrap()]);
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success());
    assert!(
        so.contains("FAIL  serial port /dev/ttyNOSUCH1 does not exist")
            && so.contains("fix: USB gadget"),
        "{so}"
    );
    let _ = std::fs::remove_file(&p);
}

#[cfg(feature = "sim")]
#[test]
fn doctor_checks_that_a_tcp_sink_can_listen() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let p = tmp("doc-tcp.toml");
    std::fs::write(
        &p,
        format!("[link]\nsink = \"tcp:127.0.0.1:{port}\"\n[camera]\ndevice = \"sim\"\n"),
    )
    .unwrap();
    let out = traxbox(&["doctor", "--profile", p.to_str().unwrap()]);
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{so}");
    assert!(
        so.contains(&format!(
            "FAIL  cannot listen on tcp:127.0.0.1:{port}: the port is in use"
        )) && so.contains("systemctl status traxbox"),
        "{so}"
    );
    drop(taken);
    let out = traxbox(&["doctor", "--profile", p.to_str().unwrap()]);
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{so}");
    assert!(
        so.contains(&format!("trax-game --port tcp:HOST:{port}")),
        "{so}"
    );
    let _ = std::fs::remove_file(&p);
}

#[cfg(feature = "sim")]
#[test]
fn numeric_options_take_negative_values() {
    let dir = tmp("neg");
    let _ = std::fs::remove_dir_all(&dir);
    let out = traxbox(&["sim", "render", "--seed", "4", "-o", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frame = dir.join("frame-0000.png");
    let out = traxbox(&[
        "detect",
        "--json",
        "--distortion",
        "-0.05,0.01,0,0,0",
        "--intrinsics",
        "560,560,319.5,239.5",
        frame.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(!v["frames"][0]["tags"].as_array().unwrap().is_empty());
    // A negative value reaches the range check instead of being taken for a flag.
    fails_with(
        &["detect", "--tag-mm", "-5", frame.to_str().unwrap()],
        &["--tag-mm must be a positive size", "-5"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(feature = "sim")]
#[test]
fn calibration_sheet_layout_has_the_fixed_shape() {
    let out = traxbox(&["tags", "calibration-sheet", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["family"], "trax9");
    assert_eq!(v["tag_mm"], 30.0);
    let tags = v["tags"].as_array().unwrap();
    assert_eq!(tags.len(), 30);
    let c = tags[0]["corners_mm"].as_array().unwrap();
    assert_eq!(c.len(), 4);
    // TL, TR, BR, BL with y down the page: TR is right of TL, BL below it, 30 mm apart.
    let xy = |k: usize| [c[k][0].as_f64().unwrap(), c[k][1].as_f64().unwrap()];
    assert_eq!(xy(1)[0] - xy(0)[0], 30.0);
    assert_eq!(xy(3)[1] - xy(0)[1], 30.0);
    let svg = tmp("calib.svg");
    let out = traxbox(&[
        "tags",
        "calibration-sheet",
        "--paper",
        "letter",
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("width=\"215.9mm\"") && text.contains("tag side 30 mm"));
    let _ = std::fs::remove_file(&svg);
    fails_with(
        &["tags", "calibration-sheet", "--paper", "a5", "--json"],
        &["unknown paper \"a5\"", "a4, a3 or letter"],
    );
}

#[cfg(feature = "sim")]
#[test]
fn calibrate_writes_a_profile_or_nothing() {
    let dir = tmp("calviews");
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let out = traxbox(&[
        "sim",
        "render",
        "--scene",
        "calibration",
        "--views",
        "12",
        "--seed",
        "5",
        "--distortion",
        "-0.25,0.06,0,0,0",
        "-o",
        d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["camera"]["dist"][0], -0.25);
    assert_eq!(truth["frames"].as_array().unwrap().len(), 12);
    let profile = tmp("cal.toml");
    let out = traxbox(&["calibrate", "--images", d, "-o", profile.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("RMS reprojection error"), "{stdout}");
    let p = board_config::Profile::load(&profile).expect("the written profile loads");
    let i = p.camera.intrinsics.expect("intrinsics written");
    assert!((i.fx / 560.0 - 1.0).abs() < 0.005, "fx {}", i.fx);
    assert!(
        (p.camera.distortion[0] + 0.25).abs() < 0.01,
        "{:?}",
        p.camera.distortion
    );
    let out = traxbox(&["doctor", "--profile", profile.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("camera calibrated: fx"));
    // Three views are too few: an error and no profile.
    for k in 3..12 {
        std::fs::remove_file(dir.join(format!("view-{k:04}.png"))).unwrap();
    }
    let none = tmp("none.toml");
    fails_with(
        &["calibrate", "--images", d, "-o", none.to_str().unwrap()],
        &["only 3 usable view(s)", "at least 4"],
    );
    assert!(!none.exists());
    if cfg!(not(feature = "camera")) {
        fails_with(
            &[
                "calibrate",
                "--source",
                "v4l:/dev/video0",
                "-o",
                none.to_str().unwrap(),
            ],
            &["camera support"],
        );
        assert!(!none.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&profile);
}

#[test]
fn tags_list_needs_no_simulator() {
    let out = traxbox(&["tags", "list", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["family"], "trax9");
    assert_eq!(v["codes"].as_array().unwrap().len(), 13);
    let out = traxbox(&["tags", "list"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("board upper-left") && text.contains("track"),
        "{text}"
    );
}

/// What a build without the simulator says for everything that needs it.
#[cfg(not(feature = "sim"))]
const NO_SIM: [&str; 2] = [
    "this traxbox was built without the simulator",
    "needs the `sim` feature (cargo build -p traxbox --features sim)",
];

#[cfg(not(feature = "sim"))]
#[test]
fn without_the_simulator_its_commands_name_the_feature() {
    let dir = tmp("nosim");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let sim_profile = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../board-config/profiles/sim.toml"
    );
    let (png, svg) = (out("tag.png"), out("sheet.svg"));
    let d = dir.to_str().unwrap();
    let cases: [(&[&str], &str); 8] = [
        (
            &["run", "--source", "sim", "--sink", "stdout"],
            "`--source sim`",
        ),
        (
            &["run", "--source", "sim:direct_spot", "--sink", "stdout"],
            "`--source sim`",
        ),
        (&["run", "--profile", sim_profile], "`--source sim`"),
        (
            &["doctor", "--preview", &png, "--source", "sim"],
            "`--source sim`",
        ),
        (&["sim", "render", "-o", d], "`traxbox sim render`"),
        (
            &["tags", "render", "--id", "1", "-o", &png],
            "`traxbox tags render`",
        ),
        (&["tags", "sheet", "-o", &svg], "`tags sheet`"),
        (
            &["tags", "calibration-sheet", "--json"],
            "`tags calibration-sheet`",
        ),
    ];
    for (args, what) in cases {
        fails_with(args, &[NO_SIM[0], what, NO_SIM[1]]);
    }
    // Nothing was written.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(not(feature = "sim"))]
#[test]
fn without_the_simulator_doctor_fails_the_sim_profile_with_the_fix() {
    let sim = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../board-config/profiles/sim.toml"
    );
    let out = traxbox(&["doctor", "--profile", sim]);
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{so}");
    assert!(
        so.contains(&format!("FAIL  {}", NO_SIM[0])) && so.contains("`sim` feature"),
        "{so}"
    );
}

/// Frames saved on a board (a directory of PNGs) still run, and detect still reads files.
#[cfg(not(feature = "sim"))]
#[test]
fn without_the_simulator_dir_frames_run_and_detect_reads_images() {
    let dir = tmp("nosim-frames");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for k in 0..3 {
        image::GrayImage::from_pixel(640, 480, image::Luma([200u8]))
            .save(dir.join(format!("frame-{k:04}.png")))
            .unwrap();
    }
    let bin = tmp("nosim.bin");
    let out = traxbox(&[
        "run",
        "--source",
        &format!("dir:{}", dir.display()),
        "--sink",
        &format!("file:{}", bin.display()),
        "--log-level",
        "warn",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Hello and three frames at least, each ending in the 0x00 delimiter.
    let bytes = std::fs::read(&bin).unwrap();
    assert!(bytes.iter().filter(|&&b| b == 0).count() >= 4, "{bytes:?}");
    let frame = dir.join("frame-0000.png");
    let out = traxbox(&["detect", "--json", frame.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["frames"][0]["tags"].as_array().map(Vec::len), Some(0));
    let _ = std::fs::remove_file(&bin);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A box without the simulator still calibrates, with the project's sheet built in: views
/// without the sheet are refused for what they lack, not for a missing feature.
#[cfg(not(feature = "sim"))]
#[test]
fn without_the_simulator_calibrate_reads_views_with_the_built_in_sheet() {
    let dir = tmp("nosim-calib");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for k in 0..4 {
        image::GrayImage::from_pixel(320, 240, image::Luma([180u8]))
            .save(dir.join(format!("view-{k:04}.png")))
            .unwrap();
    }
    let toml = dir.join("camera.toml");
    let out = traxbox(&[
        "calibrate",
        "--images",
        dir.to_str().unwrap(),
        "-o",
        toml.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "blank views calibrated: {text}");
    assert!(!text.contains(NO_SIM[0]), "{text}");
    assert!(
        text.contains("4 image(s)") || text.contains("view"),
        "{text}"
    );
    assert!(!toml.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
