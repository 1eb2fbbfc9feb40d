PYTHON ?= python

.PHONY: bench bench-quick test readme

# Validation benchmark beside trimesh / manifold3d (/ libigl if importable); see benchmarks/README.md.
bench:
	$(PYTHON) benchmarks/bench_validate.py $(BENCH_ARGS)

bench-quick:
	$(PYTHON) benchmarks/bench_validate.py --quick $(BENCH_ARGS)

test:
	$(PYTHON) -m pytest -q

# Regenerate the README's operator table from the registry.
readme:
	$(PYTHON) -c "import pathlib; from facelsys.runtime.ops.catalog import operators_markdown as t; p = pathlib.Path('README.md'); s = p.read_text(); a, b = '<!-- operators:begin -->\n', '<!-- operators:end -->'; p.write_text(s[: s.index(a) + len(a)] + t() + s[s.index(b):])"
