"""Studies built on the cowsim Python API (cow_coordinator.api): progressive-stenosis sweeps
(sweep), autoregulation curves (autoregulation), the reproduction of the paper (reproduce) and
the benchmarks (bench); their `cow` sub-commands are registered in cli.COMMANDS."""
