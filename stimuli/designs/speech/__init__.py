"""Speech audio: synthesis and recordings, the stop detector, stop re-timing."""
