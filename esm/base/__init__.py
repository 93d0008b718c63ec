"""What every stage shares: diagnostics with positions, safe reading and writing of files, progress.

Nothing here imports any other part of esm."""
