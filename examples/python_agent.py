"""A pushoff sim agent in Python: leases trials from a pushoff server over Zenoh, runs them and
puts their outcomes back, with the same protocol as `pushoff-agent run` (the JSON Schemas are
written by `pushoff-server schemas --out schemas`: lease_request, lease_reply, trial_outcome,
rollout_outcome, skill_answer).

Each trial is run here by the `pushoff-agent rollout --json` binary (on PATH, or give its path
with --rollout-binary) on the skill the server serves for the trial's condition: replace
`run_trial` by a call into your own simulator to take part with it.

    pip install eclipse-zenoh
    python3 examples/python_agent.py --connect tcp/127.0.0.1:7447

Stop it with Ctrl-C: the trial in hand is finished and its outcome put first.
"""

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import zenoh

SCHEMA_VERSION = 2  # of lease replies and outcomes (README, "The agent contract")
LEASE_REQUEST_SCHEMA_VERSION = 3  # a lease request says the build that runs the rollouts


def condition_name(c):
    def angle(a):
        return f"{a:g}"

    return f"{c['speed']}-{angle(c['entry_deg'])}-{angle(c['exit_deg'])}"


def ask(session, key, payload=None, timeout=5.0):
    """The first reply's JSON, or raises with the server's error text."""
    for reply in session.get(key, payload=payload, timeout=timeout, express=True):
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_bytes())
        raise RuntimeError(f"{key}: {json.loads(reply.err.payload.to_bytes())['error']}")
    return None


def human_skill(session, prefix, trial):
    """The skill of the trial's condition (the unretargeted human one: retargeting is the
    simulator's job), checked against the revision the trial was made from."""
    c = trial["condition"]
    key = f"{prefix}/skill/human/{c['speed']}/{c['entry_deg']:g}/{c['exit_deg']:g}"
    answer = ask(session, key)
    if answer is None or answer["revision"] != trial["skill_revision"]:
        return None
    return answer["skill"]


def run_trial(binary, trial, skill):
    """One rollout of the trial: the outcome as a dict (pushoff_proto::RolloutOutcome)."""
    library = {
        "schema_version": 1,
        "source": "one skill from a pushoff server",
        "n_recordings": skill["n_pushes"],
        "settings": [],
        "skills": [skill],
    }
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(library, f)
    command = [binary, "rollout", "--robot", trial["robot"], "--condition", condition_name(trial["condition"]),
               "--phi", repr(trial["phi_deg"]), "--inv-k", repr(trial["inv_k"]), "--skills", f.name, "--json"]
    # A run that tunes the push's duration sends its exponent; the outcome must echo it.
    if trial.get("time_exponent") is not None:
        command += ["--time-exponent", repr(trial["time_exponent"])]
    try:
        # In a session of its own: a Ctrl-C at the terminal is this agent's to handle (it lets
        # the rollout in hand finish), not the rollout's.
        done = subprocess.run(command, capture_output=True, text=True, check=True, start_new_session=True)
    finally:
        os.unlink(f.name)
    return json.loads(done.stdout)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--connect", default="tcp/127.0.0.1:7447")
    p.add_argument("--prefix", default="pushoff")
    p.add_argument("--id", default=f"py-{socket.gethostname()}-{os.getpid()}")
    p.add_argument("--robots", default="pushbot,ballbot", help="robots the rollout binary ships")
    p.add_argument("--rollout-binary", default="pushoff-agent")
    p.add_argument("--max-trials", type=int, default=0, help="stop after this many (0: never)")
    args = p.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("connect/timeout_ms", "-1")  # wait for a server that is not up yet
    # The rollouts are the binary's: its build ({"version", "target"}) goes in every request, so
    # the server audits this agent at its own rate, not at the rate of another build.
    try:
        build = json.loads(subprocess.run([args.rollout_binary, "build"], capture_output=True, text=True,
                                          check=True).stdout)
    except (OSError, subprocess.CalledProcessError, ValueError) as e:
        sys.exit(f"python_agent.py: cannot run {args.rollout_binary!r} build ({e}): put pushoff-agent on PATH "
                 "or give its path with --rollout-binary")
    request = json.dumps({"schema_version": LEASE_REQUEST_SCHEMA_VERSION, "agent": args.id,
                          "robots": args.robots.split(","), "max_trials": 1, "build": build})
    # zenoh.open waits for the server here and a Ctrl-C does not reach Python while it does:
    # open in a thread, so that a Ctrl-C before the server answers stops at once (no trial in hand).
    print(f"agent {args.id}: connecting to {args.connect} (waiting for the server if it is not up; Ctrl-C to stop)",
          flush=True)
    opened = {}

    def open_session():
        try:
            opened["session"] = zenoh.open(conf)
        except Exception as e:  # noqa: BLE001 (reported below)
            opened["error"] = e

    opener = threading.Thread(target=open_session, daemon=True)
    opener.start()
    try:
        while opener.is_alive():
            opener.join(0.2)
    except KeyboardInterrupt:
        print(f"agent {args.id}: stopped before the server answered (no trial in hand)", flush=True)
        os._exit(0)  # the opening thread is still inside zenoh
    if "error" in opened:
        sys.exit(f"python_agent.py: cannot open the zenoh session: {opened['error']}")
    # From here a Ctrl-C (or SIGTERM) lets the trial in hand finish and its outcome go out first;
    # a second one stops at once.
    stop = threading.Event()

    def on_signal(signum, frame):
        if stop.is_set():
            os._exit(130)
        stop.set()
        print("stopping: finishing the trial in hand (a second Ctrl-C stops at once)", file=sys.stderr, flush=True)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    done = 0
    with opened["session"] as session:
        # The server watches this token: if this process dies, its trials go to other agents.
        token = session.liveliness().declare_token(f"{args.prefix}/agent/{args.id}")
        print(f"agent {args.id} working for {args.connect}", flush=True)
        answered_at, said = time.monotonic(), False
        while not stop.is_set() and (args.max_trials == 0 or done < args.max_trials):
            try:
                reply = ask(session, f"{args.prefix}/lease/*", payload=request)
            except RuntimeError as e:
                # For example: our liveliness token has not reached the server yet.
                print(f"lease refused: {e}", file=sys.stderr)
                stop.wait(0.2)
                continue
            if reply is None:  # no server yet, or it restarts: wait
                if not said and time.monotonic() - answered_at >= 10:
                    print(f"agent {args.id}: no answer to its lease requests for 10 s: is `pushoff-server run` "
                          f"serving at {args.connect}? (`pushoff-server serve` hands out no trials)", flush=True)
                    said = True
                stop.wait(1.0)
                continue
            answered_at, said = time.monotonic(), False
            if reply["kind"] == "no_work":
                if reply["finished"]:
                    break
                stop.wait(reply["retry_after_ms"] / 1000.0)
                continue
            for trial in reply["trials"]:
                skill = human_skill(session, args.prefix, trial)
                if skill is None:  # a newer library: leave the trial, its lease runs out
                    continue
                outcome = run_trial(args.rollout_binary, trial, skill)
                # The lease's secret proves the outcome is ours: nobody else can answer for it.
                message = {"schema_version": SCHEMA_VERSION, "trial": trial["id"], "lease": trial["lease"],
                           "agent": args.id, "secret": trial["secret"], "outcome": outcome}
                chunk = f"{trial['id']['campaign'].rsplit('/', 1)[1]}~{trial['id']['generation']}~{trial['id']['index']}"
                key = f"{args.prefix}/outcome/{trial['robot']}/{condition_name(trial['condition'])}/{chunk}"
                session.put(key, json.dumps(message))
                done += 1
                print(f"{trial['id']['campaign']} {chunk}: cost {outcome['cost_total']:.2f}", flush=True)
        token.undeclare()
    print(f"agent {args.id}: {done} trials run")


if __name__ == "__main__":
    main()
