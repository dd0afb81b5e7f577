# Two commands on a fresh machine with Python >= 3.10 and make:
#   make demo   -- set up .venv, plan the bundled example survey
#   make test   -- set up .venv with the test extra, run the whole suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# pytest-xdist workers for `make test` (one of them runs every SITL test, one at a time)
TEST_WORKERS ?= auto

.PHONY: demo test lint stress bench clean

$(PY):
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 10))' || { echo "uavmission needs Python >= 3.10 (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(VENV)/bin/uavmission cache warm
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p demo_out
	$(VENV)/bin/uavmission plan examples/airfield_survey.csv --airspeed 22 --firmware ardupilot --home 47.397742,8.545594,488 \
		-o demo_out/airfield_survey.plan --waypoints demo_out/airfield_survey.waypoints \
		--geojson demo_out/airfield_survey.geojson --plot demo_out/airfield_survey.png
	$(VENV)/bin/uavmission validate demo_out/airfield_survey.plan --airspeed 22 --firmware ardupilot

test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup --durations=25

lint: $(STAMP)
	$(PY) -m ruff check .

stress: $(STAMP)
	UAVMISSION_STRESS=full $(PY) -m pytest -q -m stress

bench: $(STAMP)
	$(VENV)/bin/uavmission bench dubins
	$(VENV)/bin/uavmission bench paper
	$(VENV)/bin/uavmission bench optimal
	$(VENV)/bin/uavmission bench link
	$(VENV)/bin/uavmission bench survey
	$(VENV)/bin/uavmission bench order

clean:
	rm -rf $(VENV) demo_out build *.egg-info
