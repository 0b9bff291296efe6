"""A Foxglove WebSocket client (pip install websockets), for the live view test.

    python3 tests/python/foxglove_live.py [--ready FILE] ws://127.0.0.1:8765 SECONDS TOPIC [TOPIC ...]

Connects with the subprotocol foxglove.sdk.v1, subscribes to every channel the server advertises
(and then, with --ready, creates FILE), and counts the messages received per topic until each
TOPIC has one, SECONDS have passed or the server closes the connection.
Prints one JSON object: the negotiated subprotocol, the server's name, the advertised topics with
their schema names and encodings, and the messages received per topic (with the first JSON
message of each JSON channel).
"""
import asyncio
import json
import struct
import sys
import time

import websockets

MESSAGE_DATA = 0x01


async def watch(url, seconds, wanted, ready=None):
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        channels, subscriptions, received, first = {}, {}, {}, {}
        server = None
        next_id = 1
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not all(received.get(t, 0) > 0 for t in wanted):
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(0.05, deadline - time.monotonic()))
            except (asyncio.TimeoutError, websockets.exceptions.ConnectionClosed):
                break
            if isinstance(msg, str):
                m = json.loads(msg)
                if m.get("op") == "serverInfo":
                    server = m.get("name")
                elif m.get("op") == "advertise":
                    subs = []
                    for ch in m["channels"]:
                        channels[ch["id"]] = ch
                        subscriptions[next_id] = ch
                        subs.append({"id": next_id, "channelId": ch["id"]})
                        next_id += 1
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    if ready is not None:
                        open(ready, "a").close()
            elif msg and msg[0] == MESSAGE_DATA:
                (sub,) = struct.unpack_from("<I", msg, 1)
                ch = subscriptions.get(sub)
                if ch is None:
                    continue
                topic = ch["topic"]
                received[topic] = received.get(topic, 0) + 1
                if ch.get("encoding") == "json" and topic not in first:
                    first[topic] = json.loads(msg[1 + 4 + 8:])
        return {
            "subprotocol": ws.subprotocol,
            "server": server,
            "advertised": {ch["topic"]: {"schema": ch.get("schemaName"), "encoding": ch.get("encoding")}
                           for ch in channels.values()},
            "received": received,
            "first": first,
        }


if __name__ == "__main__":
    args, ready = sys.argv[1:], None
    if args[:1] == ["--ready"]:
        ready, args = args[1], args[2:]
    url, seconds, wanted = args[0], float(args[1]), args[2:]
    print(json.dumps(asyncio.run(watch(url, seconds, wanted, ready))))
