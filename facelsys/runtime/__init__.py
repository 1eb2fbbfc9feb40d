"""The runtime: runs a compiled program (an `ir.Program`) on a seed mesh.

The interpreter applies rules and schemes generation by generation; evaluate gives expressions
their per-face values; predict counts faces before anything is built; paint, labelling and
diagnose do what their names say. The runtime builds on the core, io, ops, schemes, lang and
compiler layers (tests/test_layers.py); only the driver and the front ends build on it.
"""
