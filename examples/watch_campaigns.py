"""Watch a pushoff server's campaigns from Python (pip install eclipse-zenoh): every campaign
status it publishes on {prefix}/campaign/** as a line, and each campaign's convergence (its best
c_t after each step) into a CSV file to plot or load in a notebook.

    python3 examples/watch_campaigns.py --connect tcp/127.0.0.1:7447 --csv convergence.csv
    python3 examples/watch_campaigns.py --until-done      # stop once every campaign is done

It may start before the server (it waits for it). It asks {prefix}/status every 2 s for how many
campaigns the run has; with --until-done it stops when all are done. The CSV's columns: campaign,
generation, evaluations, best_cost_total, best_phi_deg, best_inv_k, best_pos_error_m, done (one
row per status published, in the order they came).
"""

import argparse
import csv
import json
import os
import queue
import sys
import threading
import time

import zenoh

CSV_COLUMNS = ["campaign", "generation", "evaluations", "best_cost_total", "best_phi_deg", "best_inv_k",
               "best_pos_error_m", "done"]


def condition_name(c):
    return f"{c['speed']}-{c['entry_deg']:g}-{c['exit_deg']:g}"


def status(session, prefix):
    """The server's status (a dict, pushoff_proto::ServerStatus), or None without an answer."""
    for reply in session.get(f"{prefix}/status", timeout=1.5, express=True):
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_bytes())
    return None


def line(s):
    b = s.get("best")
    best = "no outcome yet" if b is None else \
        f"best c_t {b['cost_total']:.1f} at phi {b['phi_deg']:.1f} deg, 1/k {b['inv_k']:.6f}"
    return (f"campaign {s['robot']}/{condition_name(s['condition'])}: generation {s['generation']}, "
            f"{s['evaluations']}/{s['max_evaluations']} rollouts, {best}{', done' if s['done'] else ''}")


def row(s):
    b = s.get("best") or {}
    return {"campaign": f"{s['robot']}/{condition_name(s['condition'])}", "generation": s["generation"],
            "evaluations": s["evaluations"], "best_cost_total": repr(b["cost_total"]) if b else "",
            "best_phi_deg": repr(b["phi_deg"]) if b else "", "best_inv_k": repr(b["inv_k"]) if b else "",
            "best_pos_error_m": "" if b.get("pos_error_m") is None else repr(b["pos_error_m"]),
            "done": str(s["done"]).lower()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--connect", default="tcp/127.0.0.1:7447", help="the server's endpoint")
    parser.add_argument("--prefix", default="pushoff")
    parser.add_argument("--csv", help="write each campaign's convergence here")
    parser.add_argument("--until-done", action="store_true", help="stop once every campaign is done")
    args = parser.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    # Wait for a server that is not up yet instead of failing (Zenoh retries the connection).
    conf.insert_json5("connect/timeout_ms", "-1")
    conf.insert_json5("connect/exit_on_failure", "false")
    print(f"watching {args.prefix}/campaign/** at {args.connect} (waiting for the server if it is not up; "
          f"Ctrl-C to stop)", flush=True)
    opened = {}

    def open_session():
        try:
            opened["session"] = zenoh.open(conf)
        except zenoh.ZError as e:
            opened["error"] = str(e).split(" at /")[0].strip()

    opener = threading.Thread(target=open_session, daemon=True)
    opener.start()
    try:
        while opener.is_alive():
            opener.join(0.2)
    except KeyboardInterrupt:
        os._exit(0)  # the opening thread is still inside zenoh
    if "error" in opened:
        sys.exit(f"watch_campaigns.py: cannot open the zenoh session: {opened['error']}")

    published = queue.Queue()
    rows = []
    with opened["session"] as session:
        # A callback puts each publication on the queue; this thread prints and records them.
        sub = session.declare_subscriber(f"{args.prefix}/campaign/**",
                                         lambda sample: published.put(sample.payload.to_bytes()))
        next_poll, total, done = 0.0, None, False
        try:
            while not done:
                if time.monotonic() >= next_poll:
                    next_poll = time.monotonic() + 2.0
                    s = status(session, args.prefix)
                    if s is not None:
                        if total is None:
                            print(f"server up: {s['campaigns_done']} of {s['campaigns']} campaigns done, "
                                  f"{s['evaluations']} rollouts", flush=True)
                        total = s["campaigns"]
                        done = args.until_done and total > 0 and s["campaigns_done"] >= total
                try:
                    payload = published.get(timeout=0.1)
                except queue.Empty:
                    continue
                s = json.loads(payload)
                print(line(s), flush=True)
                rows.append(row(s))
        except KeyboardInterrupt:
            pass
        # The last steps' publications, which may arrive just after the status that says done.
        while True:
            try:
                s = json.loads(published.get(timeout=0.5))
            except queue.Empty:
                break
            print(line(s), flush=True)
            rows.append(row(s))
        sub.undeclare()
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
            w.writeheader()
            w.writerows(rows)
        print(f"{len(rows)} statuses -> {args.csv}", flush=True)
    if done:
        print(f"all {total} campaigns done", flush=True)


if __name__ == "__main__":
    main()
