"""The watch: a run compared with the model cycle by cycle, flagged or stopped the moment
it departs from prediction (issue 23; docs/watch.md). One idea per module:

- features: a cycle's residual as a few numbers per channel (mean, harmonics);
- cycles: a run cut into cycles, each predicted from its measured start (model/comparison);
- signatures: what each candidate cause does to the features;
- whitening: the features centred and whitened on the good cycles (Ledoit-Wolf shrinkage);
- statistics: chi-squared, Page's CUSUMs along the signatures, Crosier's for the rest;
- thresholds: from a target mean time between false alarms, by bootstrap over good cycles;
- settings: the good cycles, the targets, the shift tuned to;
- reference: all of it learnt from the good cycles;
- detector: the statistics stepped per cycle, warn and stop with hysteresis, the cause ranked;
- replay: the watch over a run's cycles (Watcher), and replayed over a recorded run.
"""

from model.watch.detector import Detector, Event
from model.watch.replay import RunWatch, TooShort, Watcher, watch_run
from model.watch.settings import Settings

__all__ = ["Detector", "Event", "RunWatch", "Settings", "TooShort", "Watcher", "watch_run"]
