"""One stimulus end to end: its settings, rendering, sidecar and the inputs that time it."""
