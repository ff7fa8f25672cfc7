"""pixel_b2pd: DrQ-v2, RAD, SAC and TD3 with Bidirectional Behavior Prior Distillation."""

import os

# PyTorch's CPU allocator backs buffers of 2 MB and more with transparent huge pages when this is set
# (read once, at torch's first allocation, so it is set on import, before torch). A pixel update allocates
# dozens of ~50 MB activations; faulting each in 4 KB pages cost ~15% of its time (docs/performance.md).
# THP_MEM_ALLOC_ENABLE=0 in the environment opts out.
os.environ.setdefault("THP_MEM_ALLOC_ENABLE", "1")

__version__ = "0.1.0"
