"""cpo's foundation, imported by every layer and importing nothing of cpo above it: errors,
timing (the Deadline), params (dataclasses and KEY=VALUE), paths, atomic writes, progress,
provenance, schema (versioned documents), the memory budget, checksums, and the shared
vocabulary: the Instance and its format, the Camera, the quality functions."""
