"""File input and output: atomic writes, recordings, bills of materials."""
