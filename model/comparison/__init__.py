"""A measured run beside the model's prediction: the one comparison regen makes.

Both reports use it: the diagnosis (model/diagnosis/, regen diagnose) and the validation
report (campaign/report/, regen report). One idea per module:

- convention: residual = measured - predicted, NRMSE over the measured range;
- measured_run: MeasuredRun, a recorded run (samples and conditions) and the model's
  experiment driven by its displacement;
- noise: a channel's measurement noise from its samples;
- start: where the prediction starts (Start: from the measured state, the diagnosis; or
  settled from rest after a lead-in, the validation report);
- decimation: picked samples (the diagnosis) or block means (the validation report);
- grid: a run prepared onto the comparison grid for a start (PreparedRun);
- prediction: the model's prediction on that grid;
- window: which compared samples a comparison is judged over, by its start.
"""

from model.comparison.convention import measured_range, nrmse, residual

__all__ = ["measured_range", "nrmse", "residual"]
