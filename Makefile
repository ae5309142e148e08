# dance_keypose — every entry point creates its environment when needed.
#   make demo       set up .venv and run Detect Key Poses on the first sample scene
#   make test       set up .venv (Python 3.13, bpy 5.3.1) and run the whole suite
#   make test-lts   the same in .venv-lts (Python 3.11, bpy 4.5 LTS)
#   make lint       ruff check (rules and line length 120 in pyproject.toml; CI runs it before the tests)
#   make bench      benchmarks (beats, key poses, whole Blender run); figures in out/bench/*.json
#   make bench-lts  the whole Blender run on Blender 4.5 LTS
#   make scenes     regenerate sample_scenes/ (with Blender 4.5 so every version opens them)
#   make extension  build installable extension zips into dist/
#   make ui-trees   redraw the Dance panels headless into docs/ui/*.txt (tests/ui/test_ui_trees.py diffs them)
# Each environment gets the pinned requirements, then this project installed editable (pip install -e .,
# no deps: the pins already hold them), so `.venv/bin/dance-keypose detect ...` runs from any folder and
# always runs this checkout's code: no re-install after an edit, one copy for the tests and the command.

VENV      := .venv
VENV_LTS  := .venv-lts
PY        := $(VENV)/bin/python
PY_LTS    := $(VENV_LTS)/bin/python
export BLENDER_USER_RESOURCES ?= $(CURDIR)/build/blender-user
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: demo test test-lts lint bench bench-lts scenes extension ui-trees clean

$(VENV)/.stamp: requirements.txt pyproject.toml blender_manifest.toml
	@test -x $(PY) || "$$(tools/find_python.sh 3.13)" -m venv $(VENV)
	$(PY) -m pip install -q -r requirements.txt
	$(PY) -m pip install -q --no-deps -e .
	@touch $@

$(VENV_LTS)/.stamp: requirements-lts.txt pyproject.toml blender_manifest.toml
	@test -x $(PY_LTS) || "$$(tools/find_python.sh 3.11)" -m venv $(VENV_LTS)
	$(PY_LTS) -m pip install -q -r requirements-lts.txt
	$(PY_LTS) -m pip install -q --no-deps -e .
	@touch $@

test: $(VENV)/.stamp
	$(PY) -m pytest -q -rs tests

test-lts: $(VENV_LTS)/.stamp
	$(PY_LTS) -m pytest -q -rs tests

lint: $(VENV)/.stamp
	$(PY) -m ruff check .

demo: $(VENV)/.stamp
	$(PY) tools/demo.py

bench: $(VENV)/.stamp
	$(PY) tools/bench.py

bench-lts: $(VENV_LTS)/.stamp
	$(PY_LTS) tools/bench_blender.py

scenes: $(VENV_LTS)/.stamp
	$(PY_LTS) sample_scenes/make_scenes.py

extension: $(VENV)/.stamp
	$(PY) tools/build_extension.py

ui-trees: $(VENV)/.stamp
	$(PY) -m tests.ui.harness

clean:
	rm -rf build dist out
