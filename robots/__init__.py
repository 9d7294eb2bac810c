"""Robot configurations shipped with ifrecon (TOML files read at run time)."""
