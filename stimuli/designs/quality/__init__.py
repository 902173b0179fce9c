"""Quality and export: validation, review pages and trial lists."""
