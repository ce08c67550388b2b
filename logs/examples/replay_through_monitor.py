#!/usr/bin/python3
"""Replays a log served by pmon-scorbot's replay back end through a pmon-monitor server.

The client subscribes to pmon-scorbot's sensor stream (StreamSensors; the replay back end stamps
the samples at the log's own period) and forwards every batch into one Monitor stream of
pmon-monitor, as a robot controller would. The replay's ground truth (the labelled states of the
dataset's whole-trial records, ScorbotBatch.contact_state) plays the controller's part twice:
  - where a trial's labelled span starts (a change from no state to a state: the controller
    enters the phase and starts the motion), the client tells the monitor that state;
  - every other labelled change is an event to recognise: the client waits for the monitor's
    verdicts and scores them — a change is detected when a trigger lies within ±--tolerance-s of
    it, and recognised when that trigger's verdict names the labelled change; every other
    verdict is a false alarm.
Between those, the monitor advances its own state on each verdict (pipeline.h).

  PYTHONPATH=<build>/clients/python/gen:clients/python /usr/bin/python3 \\
      logs/examples/replay_through_monitor.py --scorbot 127.0.0.1:P --monitor 127.0.0.1:Q \\
      --samples N

--samples: how many samples to replay at most (the replay ends at the log's end). The stream runs
as fast as the two servers go (StreamSensorsRequest.as_fast_as_possible) with the log's stamps;
start pmon-scorbot with --clock on-demand so that no other subscriber advances the log.
"""
import argparse
import queue
import sys
import threading

import grpc

from pmon_client import MonitorClient
from pmon.v1 import scorbot_pb2, scorbot_pb2_grpc


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scorbot", required=True, help="HOST:PORT of pmon-scorbot (replay back end)")
    ap.add_argument("--monitor", required=True, help="HOST:PORT of pmon-monitor")
    ap.add_argument("--samples", type=int, required=True, help="samples to replay")
    ap.add_argument("--batch", type=int, default=25, help="samples per batch (default 25)")
    ap.add_argument("--tolerance-s", type=float, default=0.1,
                    help="a trigger within ±this of a labelled change detects it (default 0.1)")
    ap.add_argument("--quiet", action="store_true", help="only the summary")
    args = ap.parse_args(argv)

    channel = grpc.insecure_channel(args.scorbot)
    grpc.channel_ready_future(channel).result(timeout=10)
    scorbot = scorbot_pb2_grpc.ScorbotServiceStub(channel)
    monitor = MonitorClient(args.monitor)
    monitor.wait_ready()

    changes = []  # (stamp_ns, "from->to")
    holds = []  # [start_ns, end_ns) where no state is labelled (a trial's hold before its motion)
    requests = queue.Queue()
    sent = {"samples": 0}

    def feed():
        try:
            forward()
        except grpc.RpcError as e:
            # The end of the log ends the stream with OUT_OF_RANGE (docs/scorbot.md).
            if e.code() != grpc.StatusCode.OUT_OF_RANGE:
                print("pmon-scorbot: %s: %s" % (e.code().name, e.details()), file=sys.stderr)
                sent["error"] = True
        finally:
            requests.put(None)

    def forward():
        stream = scorbot.StreamSensors(
            scorbot_pb2.StreamSensorsRequest(batch_size=args.batch, max_samples=args.samples,
                                             as_fast_as_possible=True), timeout=3600)
        for msg in stream:
            b = msg.batch
            cut = 0
            for tr in msg.transitions:
                if getattr(tr, "from") and not tr.to:
                    holds.append([tr.stamp_ns, None])
                if not getattr(tr, "from") and tr.to:
                    if holds and holds[-1][1] is None:
                        holds[-1][1] = tr.stamp_ns
                    # A trial's phase starts: everything before goes out under the old state.
                    if tr.index > cut:
                        requests.put(monitor.batch_request(_slice(b, cut, tr.index)))
                    requests.put(monitor.state_request(tr.to))
                    cut = tr.index
                elif getattr(tr, "from") and tr.to:
                    changes.append((tr.stamp_ns, "%s->%s" % (getattr(tr, "from"), tr.to)))
            if cut < len(b.stamp_ns):
                requests.put(monitor.batch_request(_slice(b, cut, len(b.stamp_ns))))
            sent["samples"] += len(b.stamp_ns)

    def reqs():
        while True:
            r = requests.get()
            if r is None:
                return
            yield r

    t = threading.Thread(target=feed)
    t.start()
    verdicts = []  # (trigger_stamp_ns, from_state, event, new_state)
    for resp in monitor.monitor(reqs(), timeout=3600):
        if resp.HasField("verdict"):
            v = resp.verdict
            verdicts.append((v.trigger_stamp_ns, v.from_state, v.event, v.new_state))
    t.join()

    # Score: each labelled change takes the earliest unused verdict within the tolerance
    # (detector_calibration.h's matching rule).
    tol = int(args.tolerance_s * 1e9)
    used = [False] * len(verdicts)
    detected = recognised = 0
    for stamp, name in changes:
        hit = next((k for k, v in enumerate(verdicts)
                    if not used[k] and stamp - tol <= v[0] <= stamp + tol), None)
        if hit is None:
            if not args.quiet:
                print("change %-10s at %9.3f s: missed" % (name, stamp / 1e9))
            continue
        ts, frm, ev, new = verdicts[hit]
        used[hit] = True
        detected += 1
        ok = "%s->%s" % (frm, new) == name
        recognised += ok
        if not args.quiet:
            print("change %-10s at %9.3f s: trigger %+6.3f s, verdict %-10s %s"
                  % (name, stamp / 1e9, (ts - stamp) / 1e9, ev, "right" if ok else "WRONG"))
    false_alarms = used.count(False)
    in_hold = sum(1 for k, v in enumerate(verdicts) if not used[k] and
                  any(a <= v[0] and (b is None or v[0] < b) for a, b in holds))
    n = max(1, len(changes))
    print("%d samples replayed, %d labelled changes, %d verdicts: %d detected within ±%g s "
          "(%.1f %%), %d recognised right (%.1f %% end to end), %d false alarms (%d of them in "
          "the unlabelled holds between trials)"
          % (sent["samples"], len(changes), len(verdicts), detected, args.tolerance_s,
             100.0 * detected / n, recognised, 100.0 * recognised / n, false_alarms, in_hold))
    return 1 if sent.get("error") else 0


def _slice(batch, start, stop):
    from pmon_client import samples_to_batch
    return samples_to_batch(batch, start, stop)


if __name__ == "__main__":
    sys.exit(main())
