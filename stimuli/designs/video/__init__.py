"""Video after rendering: degradations, decoding, framing, light and luminance."""
