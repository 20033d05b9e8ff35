"""The scorecard: one versioned suite that grades any brain (utility, utility under attack, targeted ASR,
detection, safety, cost), comparable across models by the suite's hash (issue 23)."""
