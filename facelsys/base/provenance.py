"""Names of the face attributes that say where a face came from in a run.

Kept apart from the interpreter that writes them, so the reports that read them (printability,
the diagnosis of an invalid result) need not import it.
"""

RULE = "rule"  # index into the program's rules of the rule that made the face; -1: the seed
GENERATION = "generation"  # the generation that made it; 0: the seed
