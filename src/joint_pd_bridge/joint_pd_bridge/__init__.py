"""1 kHz joint PD + feed-forward and swing-foot Cartesian PD over the A1 low-level UDP protocol."""
