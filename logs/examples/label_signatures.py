#!/usr/bin/python3
"""Where the force changes, relative to the labels: per event, the detector's |H| around them.

For each example of a dataset whose records start at the reset (pmon simulate --record-hold, or
pmon log import with --window-before covering the hold), H = (F(t) − F(t − ΔT)) / ΔT of fy (the
channel pmon detector calibrate chooses on the simulated cell; --channel) is measured in three
spans, and the median over the event's examples printed:
  motion   the first --tolerance-s after the commanded motion starts (motion_start_index),
  between  from there to --tolerance-s before the labelled change ("-" when the change follows
           the motion's start within twice the tolerance),
  label    ±--tolerance-s around the labelled change (where a hit has to trigger).
A change whose `label` peak is not above the `motion` and `between` peaks of the slow events
cannot be hit within the tolerance by one threshold without the motion starts triggering too.

  PYTHONPATH=<build>/clients/python/gen:clients/python /usr/bin/python3 \\
      logs/examples/label_signatures.py --data held101.pmds
"""
import argparse

import numpy as np

from pmon_client.dataset import Dataset, columns


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="dataset (.pmds) with record-hold examples")
    ap.add_argument("--channel", default="fy", help="wrench axis (default fy)")
    ap.add_argument("--delta-t-s", type=float, default=0.02, help="ΔT, s (default 0.02)")
    ap.add_argument("--tolerance-s", type=float, default=0.1, help="default 0.1")
    args = ap.parse_args(argv)
    ds = Dataset.read(args.data)
    rate = ds.header.sample_rate_hz
    lag = max(1, int(round(args.delta_t_s * rate)))
    tol = int(round(args.tolerance_s * rate))
    by_event = {}
    for ex in ds.examples:
        f = np.asarray(columns(ex.samples)[args.channel], dtype=float)
        h = np.zeros(len(f))
        h[lag:] = np.abs(f[lag:] - f[:-lag]) * rate / lag
        ms, on = ex.motion_start_index, ex.onset_index

        def peak(lo, hi):
            lo = max(lo, 0)
            return float(h[lo:hi].max()) if hi > lo else float("nan")  # no such span

        by_event.setdefault(ex.event, []).append(
            ((on - ms) / rate, peak(ms, ms + tol), peak(ms + tol, on - tol),
             peak(on - tol, on + tol + 1)))
    print("|H| of %s over ΔT %.3f s, N/s (median over each event's examples); tolerance ±%.3f s"
          % (args.channel, args.delta_t_s, args.tolerance_s))
    print("%-8s %5s %16s %8s %8s %8s" % ("event", "n", "motion->label_s", "motion", "between",
                                          "label"))
    for ev in sorted(by_event, key=lambda e: (len(e), e)):
        a = np.array(by_event[ev])
        r = [np.median(a[:, k]) if not np.isnan(a[:, k]).all() else np.nan for k in range(4)]
        cells = ["%8s" % "-" if np.isnan(v) else "%8.1f" % v for v in r[1:]]
        print("%-8s %5d %16.3f %s" % (ev, len(a), r[0], " ".join(cells)))


if __name__ == "__main__":
    main()
