PYTHON ?= python

.PHONY: bench bench-quick test readme pictures

# Validation benchmark beside trimesh / manifold3d (/ libigl if importable); see benchmarks/README.md.
bench:
	$(PYTHON) benchmarks/bench_validate.py $(BENCH_ARGS)

bench-quick:
	$(PYTHON) benchmarks/bench_validate.py --quick $(BENCH_ARGS)

test:
	$(PYTHON) -m pytest -q

# Regenerate the README's operator table from the registry.
readme:
	$(PYTHON) tools/readme_tables.py

# Pictures of every example for the README (docs/pictures/).
pictures:
	$(PYTHON) tools/pictures.py
