"""Fetch the pushing trajectory a robot executes from a pushoff server (pip install eclipse-zenoh).

    python3 examples/trajectory.py ballbot walking 0 45 [--rate-hz 200] [--frame body]
                                   [--connect tcp/127.0.0.1:7447] [--csv] [--plot push.png]

SPEED is walking, jogging or an approach speed in m/s (1.6). Prints what the trajectory is made
of (robot, condition, theta, frame, durations, approach) as one JSON line, then the hand target
per point: t_s from first contact, phase, position in the frame, velocity, expected force; with
--csv all fields as CSV instead. --plot FILE draws the hand path (needs matplotlib). On a
refusal prints the server's reason and exits with 1.
"""
import argparse
import json
import sys

import zenoh


def fetch(robot, speed, entry, exit_, rate_hz=None, frame=None, endpoint="tcp/127.0.0.1:7447",
          prefix="pushoff", timeout=5.0):
    """The trajectory answer (a dict, the JSON of the push_trajectory schema)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    params = [f"{k}={v}" for k, v in (("rate_hz", rate_hz), ("frame", frame)) if v is not None]
    selector = f"{prefix}/trajectory/{robot}/{speed}/{entry}/{exit_}"
    if params:
        selector += "?" + ";".join(params)
    with zenoh.open(conf) as session:
        # express: the reply is not held back for batching (README, "From Python").
        for reply in session.get(selector, timeout=timeout, express=True):
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_bytes())
            raise RuntimeError(json.loads(reply.err.payload.to_bytes())["error"])
    raise TimeoutError(f"{selector}: no answer within {timeout} s")


VECTORS = [("hand_in_frame_m", "m"), ("hand_velocity_in_frame_mps", "mps"),
           ("hand_acceleration_in_frame_mps2", "mps2"), ("force_offset_in_frame_m", "m"),
           ("expected_force_in_frame_n", "n")]


def print_csv(t):
    frame = t["frame"]["name"]
    header = ["t_s", "phase"]
    for name, unit in VECTORS:
        stem = name.replace("_in_frame_" + unit, "")
        header += [f"{stem}_in_{frame}_{axis}_{unit}" for axis in "xyz"]
    print(",".join(header + ["freemotion_weight"]))
    for p in t["points"]:
        row = [repr(p["t_s"]), p["phase"]]
        for name, _ in VECTORS:
            row += [repr(v) for v in p[name]]
        print(",".join(row + [repr(p["freemotion_weight"])]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robot")
    ap.add_argument("speed")
    ap.add_argument("entry")
    ap.add_argument("exit")
    ap.add_argument("--rate-hz")
    ap.add_argument("--frame")
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument("--csv", action="store_true")
    ap.add_argument("--plot")
    args = ap.parse_args()
    try:
        t = fetch(args.robot, args.speed, args.entry, args.exit, args.rate_hz, args.frame, args.connect)
    except (RuntimeError, TimeoutError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    except zenoh.ZError as e:  # no server there: Zenoh's words, without its source location
        reason = str(e).split(" at /")[0].strip()
        print(f"error: no pushoff server answers at {args.connect} ({reason}): is it running there?", file=sys.stderr)
        sys.exit(1)
    if args.csv:
        print_csv(t)
    else:
        summary = {k: t[k] for k in ("robot", "condition", "speed_mps", "interpolated", "extrapolated", "theta",
                                     "frame", "rate_hz", "push_duration_s", "blend_duration_s",
                                     "recovery_duration_s", "freemotion_hand_in_frame_m", "approach")}
        summary["points"] = len(t["points"])
        print(json.dumps(summary))
        frame = t["frame"]["name"]
        print(f"{'t_s':>7} {'phase':>8}  hand in {frame} frame (m)            velocity (m/s)              expected force (N)")
        for p in t["points"]:
            x, v, f = p["hand_in_frame_m"], p["hand_velocity_in_frame_mps"], p["expected_force_in_frame_n"]
            print(f"{p['t_s']:7.3f} {p['phase']:>8}  " + " ".join(f"{c:+.4f}" for c in x) + "  "
                  + " ".join(f"{c:+.3f}" for c in v) + "  " + " ".join(f"{c:+8.1f}" for c in f))
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        xs = [p["hand_in_frame_m"][0] for p in t["points"]]
        ys = [p["hand_in_frame_m"][1] for p in t["points"]]
        fig, ax = plt.subplots()
        ax.plot(ys, xs, label="hand target")
        ax.set_xlabel(f"y in the {t['frame']['name']} frame (m, left)")
        ax.set_ylabel(f"x in the {t['frame']['name']} frame (m, forward)")
        ax.set_title(f"{t['robot']} {t['condition']['speed']} {t['condition']['entry_deg']:g}-"
                     f"{t['condition']['exit_deg']:g}: push and recovery")
        ax.axis("equal")
        fig.savefig(args.plot)


if __name__ == "__main__":
    main()
