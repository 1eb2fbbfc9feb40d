"""The runtime: the labelled polygon mesh, its topology, geometry, validator and seed shapes.

Operators and the interpreter that runs a compiled program arrive here too; nothing in this
package imports the compiler except its IR types.
"""
