"""The rig emulator: parameters, linkage geometry, balancing, hydraulics and sampled I/O."""
