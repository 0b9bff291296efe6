"""Ask a pushoff server for a skill from Python (pip install eclipse-zenoh).

    python3 examples/query_skill.py ballbot walking 0 45 [tcp/127.0.0.1:7447]
    python3 examples/query_skill.py ballbot 1.6 0 45     # an approach speed in m/s

SPEED is walking, jogging or an approach speed in m/s (0.5-3): the server blends the walking and
jogging skills by their measured human approach speeds and says so (interpolated, speed_mps).

Prints the robot's theta and the push-off targets of the answer, or the server's refusal.
"""
import json
import sys

import zenoh


def query(robot, speed, entry, exit_, endpoint="tcp/127.0.0.1:7447", prefix="pushoff", timeout=2.0):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    with zenoh.open(conf) as session:
        key = f"{prefix}/skill/{robot}/{speed}/{entry}/{exit_}"
        # express: the reply is not held back for batching (README, "From Python").
        for reply in session.get(key, timeout=timeout, express=True):
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_bytes())
            raise RuntimeError(json.loads(reply.err.payload.to_bytes())["error"])
    raise TimeoutError(f"{key}: no answer within {timeout} s")


if __name__ == "__main__":
    robot, speed, entry, exit_ = sys.argv[1:5]
    endpoint = sys.argv[5] if len(sys.argv) > 5 else "tcp/127.0.0.1:7447"
    try:
        answer = query(robot, speed, entry, exit_, endpoint)
    except (RuntimeError, TimeoutError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    except zenoh.ZError as e:  # no server there: Zenoh's words, without its source location
        reason = str(e).split(" at /")[0].strip()
        print(f"error: no pushoff server answers at {endpoint} ({reason}): is it running there?", file=sys.stderr)
        sys.exit(1)
    print(json.dumps({
        "robot": answer["robot"],
        "condition": answer["condition"],
        "speed_mps": answer.get("speed_mps"),
        "interpolated": answer["interpolated"],
        "extrapolated": answer.get("extrapolated", False),
        "theta": answer["theta"],
        "targets": answer["skill"]["targets"],
    }, indent=2))
