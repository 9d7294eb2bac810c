"""Robot descriptions (URDF) shipped with ifrecon."""
