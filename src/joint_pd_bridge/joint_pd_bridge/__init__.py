"""1 kHz joint PD + feed-forward and swing-foot Cartesian PD over A1 UDP."""
