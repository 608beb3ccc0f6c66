"""The verbs of the `cosim` command that are not scenario runs: each module has
`add_arguments(parser)` and `run(args) -> exit code`; cosim/cli.py registers them."""
