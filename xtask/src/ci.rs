//! `cargo xtask ci`: everything CI checks, in order, from a fresh clone:
//! formatting, lints, the reference recordings' reproducibility, third-party
//! readers on every committed recording, then the whole test suite.

use std::path::{Path, PathBuf};
use std::process::Command;

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

fn step(name: &str, command: &mut Command) -> Result<(), String> {
    eprintln!("ci: {name}");
    let status = command.status().map_err(|e| format!("{name}: cannot start: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("{name}: failed ({status})")) }
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from)
}

/// A virtual environment with the third-party readers, made once and reused.
fn python_env(root: &Path) -> Result<PathBuf, String> {
    let venv = std::env::var_os("FEEL_VENV").map_or_else(|| target_dir(root).join("ci-venv"), PathBuf::from);
    let python = venv.join("bin").join("python");
    if !python.exists() {
        step("python venv", Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
    }
    step(
        "python packages",
        Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-r"])
            .arg(root.join("tests/third_party/requirements.txt")),
    )?;
    Ok(python)
}

/// Where the real ROS 2 peer's build scripts are: `FEEL_ROS2_PEER_SOURCE`,
/// else a `shared/ros2-peer` folder beside the checkout.
fn ros2_peer_source(root: &Path) -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("FEEL_ROS2_PEER_SOURCE") {
        return Some(PathBuf::from(dir));
    }
    let beside = root.parent()?.join("shared/ros2-peer");
    beside.join("build.sh").exists().then_some(beside)
}

/// ROS 2 itself against feel: real rclpy nodes over rmw_zenoh_cpp, current
/// and legacy wire formats, every ROS 2 process inside the peer's private
/// network namespace (only loopback). The peer is built once into
/// `FEEL_ROS2_PEER` (default: beside the cargo target). Required where
/// `FEEL_REQUIRE_ROS2` is set (CI); skipped, saying so, where no peer is.
fn real_ros2(root: &Path, feel: &Path, python: &Path, scratch: &Path) -> Result<(), String> {
    let Some(source) = ros2_peer_source(root) else {
        if std::env::var_os("FEEL_REQUIRE_ROS2").is_some() {
            return Err("real ROS 2: no ROS 2 peer (set FEEL_ROS2_PEER_SOURCE to its folder)".into());
        }
        eprintln!("ci: real ROS 2: skipped, no ROS 2 peer here (FEEL_ROS2_PEER_SOURCE names its folder)");
        return Ok(());
    };
    let peer =
        std::env::var_os("FEEL_ROS2_PEER").map_or_else(|| target_dir(root).join("ros2-peer"), PathBuf::from);
    step(
        "real ROS 2: build the peer (rclpy, rcl and Fast DDS wheels; rmw_zenoh_cpp current and legacy)",
        // The peer builds zenoh-c with cargo and installs from zenoh-c's own
        // target folder: feel's CARGO_TARGET_DIR would send that build elsewhere.
        Command::new(source.join("build.sh")).env("PEER", &peer).env_remove("CARGO_TARGET_DIR"),
    )?;
    if scratch.exists() {
        std::fs::remove_dir_all(scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    }
    let check = root.join("tests/ros2/check_rclpy.py");
    for (variant, env) in [("current", "env-zenoh.sh"), ("legacy", "env-zenoh-legacy.sh")] {
        // The /tf listener decodes with the CI venv's eclipse-zenoh and rosbags.
        let line = format!(
            "export FEEL_THIRD_PARTY_PYTHON='{}'; . '{}'; python '{}' live '{}' {variant} '{}'",
            python.display(),
            peer.join(env).display(),
            check.display(),
            feel.display(),
            scratch.display()
        );
        step(
            &format!(
                "real ROS 2 ({variant} rmw_zenoh_cpp): rclpy beside feel rig serve, an rclpy driver for feel \
                 record, train, explore and replay --verify"
            ),
            Command::new(source.join("netns.sh")).arg(line),
        )?;
    }
    // The rcl rig: feel built with `--features rcl` against the peer's
    // wheels, over Fast DDS (the wheels' middleware).
    let rcl_env = root.join("tests/ros2/rcl-env.sh");
    let source_env = format!(". '{}' '{}'", rcl_env.display(), peer.display());
    // With the default features: r2r's dependencies change shared crates'
    // features, so some build again either way; without the viewer, polars
    // would (11 min here, against 6 with it).
    step(
        "real ROS 2: build feel with --features rcl (r2r) against the peer's ROS 2 wheels",
        Command::new("bash")
            .arg("-c")
            .arg(format!("{source_env} && '{}' build --quiet -p feel_cli --features rcl", cargo()))
            .current_dir(root),
    )?;
    let feel_rcl = target_dir(root).join("feel-rcl");
    std::fs::copy(feel, &feel_rcl)
        .map_err(|e| format!("{} to {}: {e}", feel.display(), feel_rcl.display()))?;
    // Back to the build without rcl that the tests run.
    step(
        "rebuild feel without rcl",
        Command::new(cargo()).args(["build", "--quiet", "-p", "feel_cli"]).current_dir(root),
    )?;
    step(
        "real ROS 2 (rcl over Fast DDS): rclpy beside feel rig serve --middleware rcl, feel record and explore --rig rcl against the rclpy driver, the same contacts as over Zenoh",
        Command::new(source.join("netns.sh")).arg(format!(
            "{source_env}; python '{}' rcl '{}' '{}'",
            check.display(),
            feel_rcl.display(),
            scratch.display()
        )),
    )?;
    step(
        "real ROS 2: mcap-ros2-support on the recordings (the driver's stamps, 30 contacts), the figures",
        Command::new(python).arg(&check).arg("files").arg(feel).arg(scratch),
    )
}

/// `feel layout` for a live session (it must be docs/foxglove-layout.json,
/// the one the README points to), a reference recording, a rosbag import
/// and another hand's import, each checked by Foxglove's SDK and against its file.
fn foxglove_layouts(
    feel: &Path,
    python: &Path,
    root: &Path,
    scratch: &Path,
    live: &Path,
) -> Result<(), String> {
    let dir = scratch.join("foxglove");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let imported = |under: &str| -> Result<PathBuf, String> {
        let folder = scratch.join(under).join("imported");
        let mut found: Vec<PathBuf> = std::fs::read_dir(&folder)
            .map_err(|e| format!("{}: {e}", folder.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .flat_map(|d| std::fs::read_dir(d).into_iter().flatten().filter_map(|e| e.ok().map(|e| e.path())))
            .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
            .collect();
        found.sort();
        found.into_iter().next().ok_or_else(|| format!("{}: no imported recording", folder.display()))
    };
    let files = [
        ("live", live.to_path_buf()),
        ("recording", root.join("recordings/box1/session-07.mcap")),
        ("rosbag", imported("rosbag")?),
        ("any-hand", imported("any-hand")?),
    ];
    let mut check = Command::new(python);
    check.arg(root.join("tests/third_party/check_foxglove.py"));
    for (name, file) in &files {
        let layout = dir.join(format!("{name}.json"));
        step(
            &format!("feel layout {}", file.display()),
            Command::new(feel).arg("layout").arg(file).arg("--out").arg(&layout).arg("--force"),
        )?;
        check.arg(&layout).arg(file);
    }
    let shipped = root.join("docs/foxglove-layout.json");
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    if read(&shipped)? != read(&dir.join("live.json"))? {
        return Err(format!(
            "{} is not what `feel layout` writes for a live session on the simulator now; write it with `feel layout LIVE.mcap --out {} --force`",
            shipped.display(),
            shipped.display()
        ));
    }
    step("third-party: Foxglove's SDK on feel layout's layouts, each against its file", &mut check)
}

fn has_nextest() -> bool {
    Command::new(cargo()).args(["nextest", "--version"]).output().is_ok_and(|o| o.status.success())
}

/// The CI's steps, in the order they run. Long for a reason: it is the one
/// list of what CI checks, read top to bottom; each step is a call.
pub fn run(root: &Path, _args: &[String]) -> Result<(), String> {
    step(
        "cargo fmt --check",
        Command::new(cargo()).args(["fmt", "--all", "--", "--check"]).current_dir(root),
    )?;
    step(
        "cargo clippy",
        Command::new(cargo())
            .args(["clippy", "--workspace", "--all-targets", "--quiet", "--", "-D", "warnings"])
            .current_dir(root),
    )?;
    step(
        "cargo clippy --no-default-features (feel without the Rerun viewer, the core crates alone)",
        Command::new(cargo())
            .args([
                "clippy",
                "--workspace",
                "--all-targets",
                "--no-default-features",
                "--quiet",
                "--",
                "-D",
                "warnings",
            ])
            .current_dir(root),
    )?;
    step(
        "cargo doc --no-deps, warnings as errors",
        Command::new(cargo())
            .args(["doc", "--no-deps", "--workspace", "--quiet"])
            .env("RUSTDOCFLAGS", "-D warnings")
            .current_dir(root),
    )?;
    crate::unify::check(root)?;
    crate::recordings::run(root, &["--check".into()])?;
    // Build every test (and with them the `feel` binary) once, with the
    // test build's feature set, so nothing is compiled twice.
    let nextest = has_nextest();
    if nextest {
        step(
            "build tests",
            Command::new(cargo()).args(["nextest", "run", "--workspace", "--no-run"]).current_dir(root),
        )?;
    } else {
        step(
            "build tests",
            Command::new(cargo()).args(["test", "--workspace", "--no-run"]).current_dir(root),
        )?;
    }
    let feel = target_dir(root).join("debug").join("feel");
    let python = python_env(root)?;
    step(
        "third-party readers on recordings/",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_recordings.py"))
            .arg(&feel)
            .arg(root.join("recordings")),
    )?;
    // Fresh every run: feel refuses to replace outputs it did not make now.
    let scratch = target_dir(root).join("ci-results-check");
    if scratch.exists() {
        std::fs::remove_dir_all(&scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    }
    step(
        "third-party: polars on replay results",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_results.py"))
            .arg(&feel)
            .arg(root.join("recordings"))
            .arg(&scratch),
    )?;
    step(
        "third-party: polars on converted tables",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_tables.py"))
            .arg(&feel)
            .arg(scratch.join("tables"))
            .arg(root.join("recordings/box1/session-07.mcap"))
            .arg(root.join("recordings/triangle/session-02.mcap")),
    )?;
    step(
        "third-party: feel recover's output in mcap and rosbags",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_recover.py"))
            .arg(&feel)
            .arg(root.join("recordings/box1/session-07.mcap"))
            .arg(scratch.join("recover")),
    )?;
    step(
        "third-party: rosbags writes bags, feel import rosbag segments them",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_rosbag_import.py"))
            .arg(&feel)
            .arg(root.join("recordings"))
            .arg(scratch.join("rosbag")),
    )?;
    step(
        "third-party: a lab's own world (rosbags-written bags of its objects, topics and rate) through import, info, train, classify, replay and report",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_lab_world.py"))
            .arg(&feel)
            .arg(root.join("recordings"))
            .arg(scratch.join("lab")),
    )?;
    step(
        "third-party: another hand (rosbags-written bags of a 16-joint hand) through import --channels, info, train, model show, classify, replay and convert, read back by mcap and polars",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_any_hand.py"))
            .arg(&feel)
            .arg(root.join("recordings"))
            .arg(scratch.join("any-hand")),
    )?;
    step(
        "third-party: the simulated gripper (feel record --hand gripper) through mcap, yourdfpy, polars, train, classify, replay, report, explore and Rerun",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_gripper.py"))
            .arg(&feel)
            .arg(python.with_file_name("rerun"))
            .arg(root.join("recordings"))
            .arg(scratch.join("gripper")),
    )?;
    step(
        "third-party: a Python ROS 2 peer (eclipse-zenoh, rosbags) against feel's ROS 2 rig and feel rig serve",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_ros2.py"))
            .arg(&feel)
            .arg(root.join("recordings/box1/session-07.mcap"))
            .arg(scratch.join("ros2")),
    )?;
    real_ros2(root, &feel, &python, &scratch.join("rclpy"))?;
    // Live sessions (with /feel/decision) through the same third-party readers.
    let live = scratch.join("live");
    step(
        "live sessions on the simulator",
        Command::new(&feel)
            .args(["explore", "--model"])
            .arg(scratch.join("model.feel"))
            .args(["--object", "ball1", "--object", "box2", "--policy", "novelty", "--policy", "familiarity"])
            .args(["--threshold", "0.9", "--out"])
            .arg(&live),
    )?;
    step(
        "third-party readers on live sessions",
        Command::new(&python).arg(root.join("tests/third_party/check_recordings.py")).arg(&feel).arg(&live),
    )?;
    // Rerun's own tools on `feel view`'s .rrd and on a plain recording.
    let novelty = std::fs::read_dir(&live)
        .map_err(|e| format!("{}: {e}", live.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().contains("novelty")))
        .min()
        .ok_or_else(|| format!("{}: no novelty session", live.display()))?;
    step(
        "third-party: rosbags parses schemas/, feel_msgs is a ROS 2 package",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_schemas.py"))
            .arg(root.join("schemas"))
            .arg(&novelty),
    )?;
    step(
        "third-party: yourdfpy on the robot description and /tf",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_robot.py"))
            .arg(&novelty)
            .args(feel_rig::OBJECT_NAMES.map(|o| root.join(format!("recordings/{o}/session-07.mcap")))),
    )?;
    foxglove_layouts(&feel, &python, root, &scratch, &novelty)?;
    step(
        "third-party: rerun on feel view and recordings",
        Command::new(&python)
            .arg(root.join("tests/third_party/check_view.py"))
            .arg(&feel)
            .arg(python.with_file_name("rerun"))
            .arg(root.join("recordings/box1/session-07.mcap"))
            .arg(&novelty)
            .arg(scratch.join("results"))
            .arg(scratch.join("view"))
            .arg(&live)
            .arg(scratch.join("model.feel")),
    )?;
    // The test suite runs last, so its summary closes the output.
    if nextest {
        step(
            "doc tests",
            Command::new(cargo()).args(["test", "--workspace", "--doc", "--quiet"]).current_dir(root),
        )?;
        step(
            "tests",
            Command::new(cargo()).args(["nextest", "run", "--workspace", "--no-fail-fast"]).current_dir(root),
        )
    } else {
        step("tests", Command::new(cargo()).args(["test", "--workspace", "--no-fail-fast"]).current_dir(root))
    }
}
