"""From a campaign file to an ordered, checked plan: spec, fields, runs, plan, predict, limits."""
