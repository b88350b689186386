"""Planning primitives: cost maps, Field D* distance fields, paths (used by sim, rl, fleet)."""
