"""Benchmarks (``rollersim bench …``): figures and ratios measured side by side in one run, never timed tests.

One module a benchmark: `sim2dof`, `export_c`, `read_load`, `loads`, `turbine`, `optimize`, `paper`, `cli`,
`first_run`; `timing` holds what they share.
"""
