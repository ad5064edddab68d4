"""smc-lab's dashboard: a viser page over `smc_core.live.LiveRun` (commands in, snapshots out)."""
