"""feel's ROS 2 rig against ROS 2 itself: real rclpy nodes over rmw_zenoh_cpp.

Two modes:

  check_rclpy.py live FEEL VARIANT SCRATCH
      Runs inside a private network namespace (only loopback) with a ROS 2 environment sourced
      (rclpy, rmw_zenoh_cpp; $RMW_ZENOHD the router). VARIANT names the rmw_zenoh wire format
      of that environment: `current` (0.2.4 and later) or `legacy` (0.2.0-0.2.3, keyed
      attachments). It starts the router and checks:
      (a) an rclpy subscriber receives and decodes `feel rig serve`'s joint states at their rate;
      (c) the graph shows feel's node, topics, types, type hashes, QoS and durability;
      (d) the GID each message carries is its publisher's endpoint GID in the graph;
          and the served table follows the rclpy node's commands;
      (b) `feel record --rig ros2` records 30 contacts against an rclpy lock-step driver
          (tests/ros2/driver.py), four sessions of two objects; `feel train` on them; `feel
          explore --rig ros2` a live episode that `feel replay --verify` re-derives;
      (e) with the legacy build: no rclpy process aborts beside feel (each must exit 0), and
          feel talks to the legacy driver;
      and a served session: `feel record --rig ros2` against `feel rig serve` through the router.
      Leaves the recordings and the drivers' logs in SCRATCH.

  check_rclpy.py rcl FEEL_RCL SCRATCH
      Inside the namespace, with the ROS 2 wheels over Fast DDS (tests/ros2/rcl-env.sh sourced;
      FEEL_RCL a feel built with --features rcl), after `live current` has left its recordings in
      SCRATCH: `feel rig serve --middleware rcl` beside the rclpy probe ((a), (c), (d) as above);
      `feel record --rig rcl` against the rclpy driver records the same 30 contacts as the Zenoh
      rig recorded from the same session of the same driver; `feel explore --rig rcl` and `feel
      replay --verify`.

  check_rclpy.py files FEEL SCRATCH
      Outside the namespace, with the third-party readers: mcap-ros2-support decodes each
      recording; its hand joint states carry exactly the stamps the driver published; 30
      contacts each; the figures (wall times, feel's turnaround on each state: median, 99th
      percentile).
"""

import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BH8_JOINTS = ["bh_j11_joint", "bh_j21_joint", "bh_j12_joint", "bh_j22_joint", "bh_j32_joint",
              "bh_j13_joint", "bh_j23_joint", "bh_j33_joint"]
JOINT_STATE_HASH = "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
COMMAND_HASH = "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"
SESSIONS = [("disc", 1), ("disc", 2), ("lobed", 1), ("lobed", 2)]


def fail(message):
    print(f"check_rclpy: FAILED: {message}", file=sys.stderr, flush=True)
    sys.exit(1)


def wait_port(port, seconds=20):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    fail(f"nothing listens on 127.0.0.1:{port} after {seconds} s")


def finished(proc, what, timeout):
    """Waits for `proc`; its output; fails if it did not exit 0 (an abort is a signal)."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        fail(f"{what} did not finish in {timeout} s\n{err[-3000:]}")
    if proc.returncode != 0:
        how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit {proc.returncode}"
        fail(f"{what} ended with {how}\n--- stderr ---\n{err[-3000:]}")
    return out, err


def python_node(*args):
    return subprocess.Popen([sys.executable, *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def feel_env():
    """feel's environment: over rcl against the wheels, libpython preloaded for their type support."""
    env = dict(os.environ)
    if env.get("FEEL_RCL_PRELOAD"):
        env["LD_PRELOAD"] = env["FEEL_RCL_PRELOAD"]
    return env


def feel_popen(feel, *args):
    return subprocess.Popen([str(feel), *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=feel_env())


def feel_run(feel, *args, timeout=600):
    start = time.monotonic()
    proc = feel_popen(feel, *args)
    out, err = finished(proc, "feel " + " ".join(map(str, args[:2])), timeout)
    return out, err, time.monotonic() - start


def check_serve(feel, variant, scratch, *serve_args):
    """(a), (c), (d): an rclpy probe beside the served simulator (real time, 50 Hz)."""
    serve = feel_popen(feel, "rig", "serve", "--object", "box1", "--realtime", "--samples", "1500", *serve_args)
    time.sleep(1.0 if serve_args else 0.0)
    probe = python_node(HERE / "probe.py", 6)
    # /tf through a plain Zenoh session and rosbags (the wheels have no tf2_msgs for rclpy).
    third_party = os.environ.get("FEEL_THIRD_PARTY_PYTHON")
    tf = None
    if variant != "rcl" and not third_party and os.environ.get("FEEL_REQUIRE_ROS2"):
        fail("FEEL_THIRD_PARTY_PYTHON names no Python with eclipse-zenoh and rosbags for the /tf check")
    if variant != "rcl" and third_party:
        tf = subprocess.Popen([third_party, str(HERE / "tf_listener.py"), "5"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    out, probe_err = finished(probe, f"the rclpy probe ({variant})", 60)
    if serve.poll() is not None:
        fail(f"feel rig serve ended early: {serve.communicate()[1][-2000:]}")
    serve.send_signal(signal.SIGINT)
    try:
        serve.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        serve.kill()
        fail("feel rig serve did not stop on SIGINT")
    try:
        report = json.loads(out)
    except json.JSONDecodeError:
        fail(f"the rclpy probe ({variant}) exited 0 without its JSON report (stdout {out[-500:]!r})\n"
             f"--- stderr ---\n{probe_err[-3000:]}")
    (scratch / f"probe-{variant}.json").write_text(json.dumps(report, indent=1))
    tf_report = json.loads(finished(tf, "the Zenoh /tf listener", 60)[0]) if tf else None
    hand, table, graph = report["received"]["hand"], report["received"]["table"], report["graph"]

    # (a) every message decoded, at the served rate.
    if len(hand) < 100:
        fail(f"(a) the rclpy subscriber received {len(hand)} hand joint states in 6 s")
    for m in hand:
        if m["names"] != BH8_JOINTS or m["positions"] != 8:
            fail(f"(a) a hand joint state decoded as {m['names']} with {m['positions']} positions")
    rate = (len(hand) - 1) / (hand[-1]["t"] - hand[0]["t"])
    if not 40 <= rate <= 60:
        fail(f"(a) hand joint states at {rate:.1f} Hz, not the served 50 Hz")

    # (c) the graph.
    if "feel_rig_serve" not in graph["nodes"]:
        fail(f"(c) feel_rig_serve is not among the nodes {graph['nodes']}")
    expected = {"/hand/joint_states": ("sensor_msgs/msg/JointState", JOINT_STATE_HASH, "publishers"),
                "/table/joint_states": ("sensor_msgs/msg/JointState", JOINT_STATE_HASH, "publishers"),
                "/hand_controller/commands": ("std_msgs/msg/Float64MultiArray", COMMAND_HASH, "subscribers"),
                "/table_controller/commands": ("std_msgs/msg/Float64MultiArray", COMMAND_HASH, "subscribers")}
    gids = {}
    for topic, (msgtype, type_hash, side) in expected.items():
        if msgtype not in graph["topics"].get(topic, []):
            fail(f"(c) the graph has {topic} as {graph['topics'].get(topic)}, not {msgtype}")
        mine = [e for e in graph[side][topic] if e["node"] == "feel_rig_serve"]
        if len(mine) != 1:
            fail(f"(c) {len(mine)} {side} of {topic} by feel_rig_serve: {graph[side][topic]}")
        e = mine[0]
        got = (e["type"], e["type_hash"], e["reliability"], e["durability"], e["history"], e["depth"])
        want = (msgtype, type_hash, "RELIABLE", "VOLATILE", "KEEP_LAST", 10)
        if variant == "rcl":
            # DDS discovery does not announce the history or its depth.
            got, want = got[:4], want[:4]
        if got != want:
            fail(f"(c) feel_rig_serve's {side[:-1]} of {topic} shows {got}, not {want}")
        gids[topic] = e["gid"]

    # (d) the attachment's GID is the endpoint's.
    for name, messages in (("/hand/joint_states", hand), ("/table/joint_states", table)):
        wrong = [m["gid"] for m in messages if m["gid"] != gids[name]]
        if wrong:
            fail(f"(d) {len(wrong)} of {len(messages)} messages on {name} carry the GID {wrong[0]}, "
                 f"the graph gives feel's publisher {gids[name]}")

    # As robot_state_publisher: the description latched for a late joiner, /tf_static, /tf.
    descriptions = report["received"]["robot_description"]
    if len(descriptions) != 1 or "<robot" not in descriptions[0]:
        fail(f"(robot) a late rclpy subscriber to /robot_description received {len(descriptions)} descriptions")
    import xml.etree.ElementTree as ET
    links = {link.get("name") for link in ET.fromstring(descriptions[0]).iter("link")}
    served = {"/robot_description": ("std_msgs/msg/String", "TRANSIENT_LOCAL"),
              "/tf_static": ("tf2_msgs/msg/TFMessage", "TRANSIENT_LOCAL"),
              "/tf": ("tf2_msgs/msg/TFMessage", "VOLATILE")}
    if variant == "rcl":
        served = {"/robot_description": served["/robot_description"]}  # no tf2_msgs in these wheels
    for topic, (msgtype, durability) in served.items():
        mine = [e for e in graph["publishers"][topic] if e["node"] == "feel_rig_serve"]
        if [(e["type"], e["durability"]) for e in mine] != [(msgtype, durability)]:
            fail(f"(robot) feel_rig_serve's publishers of {topic}: {mine}, not one {msgtype} {durability}")
    robot = f"a late subscriber got the latched description ({len(links)} links)"
    if tf_report:
        if tf_report["errors"] or tf_report["messages"] < 100:
            fail(f"(robot) /tf: {tf_report['messages']} messages in 5 s, errors {tf_report['errors']}")
        strangers = sorted(set(tf_report["frames"] + tf_report["parents"]) - links)
        if strangers:
            fail(f"(robot) /tf names frames that are not the description's links: {strangers}")
        robot += (f"; /tf_static transient local; /tf: {tf_report['messages']} TFMessages decoded by rosbags, "
                  f"{len(tf_report['frames'])} frames, all links of the description")

    # The served rig follows the rclpy node's commands.
    x, y, z, yaw = table[-1]["position"]
    if abs(yaw - 0.3) > 0.01 or abs(z - 0.17) > 0.001:
        fail(f"the served table ended at z {z:.4f} m, yaw {yaw:.4f} rad, not the commanded 0.17 m, 0.3 rad")
    qos = "reliable volatile" if variant == "rcl" else "reliable volatile keep-last 10"
    print(f"rclpy ({variant}) (a): {len(hand)} hand joint states decoded at {rate:.1f} Hz; (c): feel_rig_serve, "
          f"4 topics, types, type hashes, {qos}; (d): {len(hand) + len(table)} "
          f"messages carry their publisher's endpoint GID; the table followed the probe's commands; {robot}",
          flush=True)


def record_with_driver(feel, variant, scratch, obj, session, out, *feel_args):
    log = scratch / f"driver-{variant}-{out.stem}.json"
    driver = python_node(HERE / "driver.py", obj, session, log)
    time.sleep(1.5)  # the driver's node in the graph
    _, err, wall = feel_run(feel, *feel_args)
    finished(driver, f"the rclpy driver ({variant}, {obj} {session})", 60)
    return json.loads(log.read_text()), wall, err


def contacts_of(feel, path):
    """Each contact's location, finger stops, stamps and matrix, from `feel info`."""
    keys = ("location", "finger_stop", "start_nanos", "end_nanos", "matrix")
    out = subprocess.run([str(feel), "info", "--json", "--matrices", str(path)], capture_output=True, text=True,
                         env=feel_env())
    if out.returncode != 0:
        fail(f"feel info {path}: {out.stderr}")
    return [{k: c[k] for k in keys} for c in json.loads(out.stdout)[0]["contacts"]]


def check_rcl(feel, scratch):
    """The rcl rig over Fast DDS against the same rclpy driver and probe."""
    check_serve(feel, "rcl", scratch, "--middleware", "rcl")
    obj, session = SESSIONS[0]
    zenoh_recording = scratch / "recordings-current" / f"{obj}-{session:02}.mcap"
    if not zenoh_recording.exists():
        fail(f"{zenoh_recording}: run `live current` first")
    recordings = scratch / "recordings-rcl"
    recordings.mkdir(parents=True, exist_ok=True)
    out = recordings / zenoh_recording.name
    out.unlink(missing_ok=True)
    _, wall, _ = record_with_driver(feel, "rcl", scratch, obj, session, out, "record", "--rig", "rcl",
                                    "--object", obj, "--session", session, "--out", out)
    over_rcl, over_zenoh = contacts_of(feel, out), contacts_of(feel, zenoh_recording)
    if len(over_rcl) != 30:
        fail(f"{out}: {len(over_rcl)} contacts over rcl, not 30")
    for i, (a, b) in enumerate(zip(over_rcl, over_zenoh)):
        if a != b:
            differs = [k for k in a if a[k] != b[k]]
            fail(f"contact {i}: over rcl its {', '.join(differs)} differ from the Zenoh rig's ({zenoh_recording})")
    live = scratch / "live-rcl.mcap"
    live.unlink(missing_ok=True)
    model = scratch / "model-current.feel"
    _, live_wall, _ = record_with_driver(feel, "rcl", scratch, "lobed", 3, live, "explore", "--rig", "rcl",
                                         "--model", model, "--object", "lobed", "--session", "3", "--policy",
                                         "novelty", "--threshold", "0.9", "--out", live)
    verified, _, _ = feel_run(feel, "replay", "--model", model, "--verify", live)
    (scratch / "walls-rcl.json").write_text(json.dumps({out.name: wall, live.name: live_wall}))
    print(f"rcl over Fast DDS: feel record --rig rcl recorded 30 contacts against the rclpy driver in {wall:.1f} s, "
          f"equal to the Zenoh rig's from the same driver session (locations, finger stops, stamps, matrices); "
          f"feel explore --rig rcl ran a live episode; feel replay --verify: "
          f"{verified.strip().splitlines()[-1] if verified.strip() else 'ok'}", flush=True)
    check_served_session(feel, "rcl", scratch)


def check_driver(feel, variant, scratch):
    """(b), (e): record, train, explore and verify against the rclpy lock-step driver."""
    recordings = scratch / f"recordings-{variant}"
    recordings.mkdir(parents=True, exist_ok=True)
    walls = {}
    for obj, session in SESSIONS:
        out = recordings / f"{obj}-{session:02}.mcap"
        out.unlink(missing_ok=True)
        _, wall, _ = record_with_driver(feel, variant, scratch, obj, session, out, "record", "--rig", "ros2",
                                        "--object", obj, "--session", session, "--out", out)
        walls[out.name] = wall
    model = scratch / f"model-{variant}.feel"
    model.unlink(missing_ok=True)
    feel_run(feel, "train", recordings, "--train-sessions", "1-2", "--out", model)
    live = scratch / f"live-{variant}.mcap"
    live.unlink(missing_ok=True)
    _, wall, _ = record_with_driver(feel, variant, scratch, "lobed", 3, live, "explore", "--rig", "ros2",
                                      "--model", model, "--object", "lobed", "--session", "3", "--policy",
                                      "novelty", "--threshold", "0.9", "--out", live)
    walls[live.name] = wall
    out, _, _ = feel_run(feel, "replay", "--model", model, "--verify", live)
    (scratch / f"walls-{variant}.json").write_text(json.dumps(walls))
    print(f"rclpy ({variant}) (b): feel record --rig ros2 recorded {len(SESSIONS)} sessions against the rclpy driver "
          f"({', '.join(f'{k} {v:.1f} s' for k, v in walls.items())}); trained; feel explore --rig ros2 ran a "
          f"live episode; feel replay --verify: {out.strip().splitlines()[-1] if out.strip() else 'ok'}", flush=True)


def check_served_session(feel, variant, scratch):
    """A whole session of `feel record` against `feel rig serve`: through rmw_zenohd, or over rcl."""
    rcl = variant == "rcl"
    serve = feel_popen(feel, "rig", "serve", "--object", "box1", "--session", "7",
                       *(("--middleware", "rcl") if rcl else ()))
    if rcl:
        time.sleep(1.5)  # DDS discovery: the served rig's node in the graph
    out = scratch / f"served-{variant}.mcap"
    out.unlink(missing_ok=True)
    _, _, wall = feel_run(feel, "record", "--rig", "rcl" if rcl else "ros2", "--object", "box1", "--session", "7",
                          "--out", out)
    serve.send_signal(signal.SIGINT)
    try:
        serve.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        serve.kill()
    walls = json.loads((scratch / f"walls-{variant}.json").read_text())
    walls[out.name] = wall
    (scratch / f"walls-{variant}.json").write_text(json.dumps(walls))
    same = ""
    if rcl:
        over_zenoh = scratch / "served-current.mcap"
        if contacts_of(feel, out) != contacts_of(feel, over_zenoh):
            fail(f"{out}: the served session's contacts over rcl differ from those over Zenoh ({over_zenoh})")
        same = ", the same contacts as over Zenoh"
    print(f"{'rcl' if rcl else 'rclpy'} ({variant}): a served session (feel record against feel rig serve "
          f"{'over Fast DDS' if rcl else 'through rmw_zenohd'}) took {wall:.1f} s{same}", flush=True)


def live(feel, variant, scratch):
    scratch.mkdir(parents=True, exist_ok=True)
    router = subprocess.Popen([os.environ["RMW_ZENOHD"]], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
    try:
        wait_port(7447)
        check_serve(feel, variant, scratch)
        check_driver(feel, variant, scratch)
        check_served_session(feel, variant, scratch)
    finally:
        router.terminate()
        router.wait(timeout=20)


def stamps_of(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                for _, channel, _, m in reader.iter_decoded_messages(topics=["/hand/joint_states"])]


def feel_info(feel, path):
    out = subprocess.run([str(feel), "info", "--json", str(path)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)[0]


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def files(feel, scratch):
    rcl = scratch / "recordings-rcl"
    if rcl.exists():
        for path in sorted(rcl.glob("*.mcap")):
            log = json.loads((scratch / f"driver-rcl-{path.stem}.json").read_text())
            if stamps_of(path) != log["stamps"]:
                fail(f"{path}: the hand joint states' stamps are not the rclpy driver's")
            ms = [t * 1000 for t in log["turnaround_s"]]
            walls = json.loads((scratch / "walls-rcl.json").read_text())
            print(f"rcl (Fast DDS) files: mcap-ros2-support decodes {path.name}; every hand joint state carries the "
                  f"driver's stamp. feel's turnaround over {len(ms)} states: median {statistics.median(ms):.2f} ms, "
                  f"99th percentile {percentile(ms, 0.99):.2f} ms; the session took {walls[path.name]:.1f} s, a "
                  f"served session {walls['served-rcl.mcap']:.1f} s",
                  flush=True)
    for variant in ("current", "legacy"):
        recordings = scratch / f"recordings-{variant}"
        turnaround = []
        for obj, session in SESSIONS:
            path = recordings / f"{obj}-{session:02}.mcap"
            log = json.loads((scratch / f"driver-{variant}-{path.stem}.json").read_text())
            stamps = stamps_of(path)
            if stamps != log["stamps"]:
                fail(f"{path}: {len(stamps)} hand joint states stamped {stamps[:3]}…, the driver published "
                     f"{len(log['stamps'])} stamped {log['stamps'][:3]}…")
            contacts = feel_info(feel, path)["contacts"]
            if len(contacts) != 30:
                fail(f"{path}: {len(contacts)} contacts, not 30")
            turnaround += log["turnaround_s"]
        live_path = scratch / f"live-{variant}.mcap"
        if stamps_of(live_path) != json.loads((scratch / f"driver-{variant}-{live_path.stem}.json").read_text())["stamps"]:
            fail(f"{live_path}: the hand joint states' stamps are not the driver's")
        walls = json.loads((scratch / f"walls-{variant}.json").read_text())
        ms = [t * 1000 for t in turnaround]
        print(f"rclpy ({variant}) files: mcap-ros2-support decodes {len(SESSIONS)} recordings and the live episode; "
              f"30 contacts each; every hand joint state carries the stamp the rclpy driver published. "
              f"feel's turnaround (driver's state to feel's next command) over {len(ms)} states: median "
              f"{statistics.median(ms):.2f} ms, 99th percentile {percentile(ms, 0.99):.2f} ms; a 30-contact "
              f"session against the driver {walls['disc-01.mcap']:.1f} s, against feel rig serve "
              f"{walls[f'served-{variant}.mcap']:.1f} s", flush=True)


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else ""
    if mode == "live" and len(sys.argv) == 5:
        live(Path(sys.argv[2]), sys.argv[3], Path(sys.argv[4]))
    elif mode == "rcl" and len(sys.argv) == 4:
        check_rcl(Path(sys.argv[2]), Path(sys.argv[3]))
    elif mode == "files" and len(sys.argv) == 4:
        files(Path(sys.argv[2]), Path(sys.argv[3]))
    else:
        fail(__doc__)


if __name__ == "__main__":
    main()
