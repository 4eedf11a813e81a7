# subt_scoring: two commands for a fresh clone.
#   make demo   set up, build, play the sample run through roslaunch, print Table I
#   make test   set up, build, run every test (pytest unit, gtest, rostest)
# Both are idempotent: what is installed and built is skipped the second time.

SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
ROOT := $(CURDIR)
VENV := $(ROOT)/.venv
PY := $(VENV)/bin/python3
WS := $(ROOT)/.ws
RESULTS := $(ROOT)/results
RATE ?= 25
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# Debian 12's own ROS Noetic packages and the tools the tests use.
APT_PACKAGES := ros-core-dev python3-rospy python3-tf2-ros python3-rosbag python3-rostest \
  python3-roslaunch catkin rosbash tf2-tools python3-tf python3-cv-bridge python3-apriltag \
  libeigen3-dev pybind11-dev liblz4-dev libbz2-dev libtf2-msgs-dev python3-dev python3-visualization-msgs python3-geometry-msgs python3-sensor-msgs \
  python3-nav-msgs python3-std-srvs libstd-srvs-dev libtf2-ros-dev python3-nose \
  libgtest-dev libgmock-dev googletest ros-message-generation ros-message-runtime \
  python3-venv python3-matplotlib python3-opencv python3-numpy python3-scipy build-essential \
  cmake rviz xvfb xauth imagemagick chromium chromium-driver catkin-lint pcl-tools python3-open3d

# Everything ROS runs with: the workspace overlay on top of Debian's ROS.
ROSENV := source $(WS)/devel/setup.bash &&
CATKIN_ARGS := -DPYTHON_EXECUTABLE=$(PY) -DCMAKE_BUILD_TYPE=Release -DCATKIN_ENABLE_TESTING=ON
# catkin_make runs in an environment without a sourced workspace: building from a shell
# that sourced .ws/devel/setup.bash would otherwise cache the workspace as its own
# underlay and leave the package unfindable.
CATKIN := env -u CMAKE_PREFIX_PATH -u ROS_PACKAGE_PATH -u PYTHONPATH -u LD_LIBRARY_PATH \
  -u PKG_CONFIG_PATH -u ROSLISP_PACKAGE_DIRECTORIES -u ROS_ROOT -u ROS_ETC_DIR catkin_make

.PHONY: setup system venv link build bags demo test unit workspace fuzz clean help sweep test-slam

help:
	@echo "make demo | make test | make build | make bags | make clouds | make clean | make test-slam | make test-repeat TEST=... | make sweep | make bench | make fuzz"

# Set-up steps print one line each; apt's, pip's and catkin's output goes to a log in
# $(LOGS), whose tail and path are printed only when the step fails.
LOGS := $(WS)/logs
# $(STEP) "what" LOG command args...: run the command quietly, as one step
STEP := step() { what=$$1; log=$$2; shift 2; mkdir -p "$$(dirname "$$log")"; echo "$$what"; \
  "$$@" > "$$log" 2>&1 || { tail -n 40 "$$log"; echo "$$what: failed (log: $$log)"; return 1; }; }; step

system:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  $(STEP) "apt: installing$$missing" $(LOGS)/apt.log sh -c "$(SUDO) apt-get update \
	    && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y $$missing"; \
	fi

$(VENV)/.installed: requirements.txt | system
	@$(STEP) "venv: $(VENV) (requirements.txt)" $(LOGS)/venv.log sh -c \
	  "/usr/bin/python3 -m venv --system-site-packages $(VENV) \
	   && $(PY) -m pip install --disable-pip-version-check -r requirements.txt"
	@touch $@

venv: $(VENV)/.installed

setup: system venv

# .ws/src/subt_scoring holds one link per top-level entry of the checkout, except
# .ws, the venvs, .git, results and sweep outputs: a single link to the checkout would put .ws inside the
# package, and rosrun's `find -L` would then find every executable twice. package.xml is
# a hard link instead: catkin_package() installs it as it finds it, and a symbolic link
# would be installed as a link that points nowhere (every make build renews it, since git
# replaces the file when it changes it).
link:
	@mkdir -p $(WS)/src
	@[ ! -L $(WS)/src/subt_scoring ] || rm $(WS)/src/subt_scoring
	@mkdir -p $(WS)/src/subt_scoring
	@for f in $$(ls -A $(ROOT)); do case $$f in .ws|.venv|.venv-evo|.venv-slam|.git|results|sweep_*) ;; \
	  package.xml) ln -f $(ROOT)/$$f $(WS)/src/subt_scoring/$$f ;; \
	  *) ln -sfn ../../../$$f $(WS)/src/subt_scoring/$$f ;; esac; done
	@find $(WS)/src/subt_scoring -maxdepth 1 -xtype l -delete

build: setup link
	@$(STEP) "build: catkin_make in $(WS) (then: source $(WS)/devel/setup.bash)" $(WS)/build.log \
	  sh -c "cd $(WS) && $(CATKIN) $(CATKIN_ARGS)"

# The sample bags are not part of the build (CMakeLists.txt: subt_generated_bag); this
# makes every one of them (subt_scoring_bags), as make test needs.
bags: build
	@$(call make_bags,subt_scoring_bags)

# Both courses' surveyed-cloud stand-ins (the EX one is no test's: make bags leaves it out)
.PHONY: clouds
clouds: build
	@$(call make_bags,course_cloud_sr course_cloud_ex)

# $(call make_bags,TARGET...): one step making those bag targets of CMakeLists.txt. The
# generators are independent single-threaded CPU work, so they run side by side: catkin_make's
# own load limit (-l = the core count) would hold them in line behind the long LiDAR bag.
make_bags = $(STEP) "bags: $(1)" $(WS)/bags.log sh -c \
  "cd $(WS) && $(CATKIN) $(CATKIN_ARGS) $(1) -j$(TEST_JOBS) -l$$(( 8 * $(TEST_JOBS) ))"

# The unit tests run in TEST_JOBS processes (pytest-xdist), each test file in one of them
# (its module fixtures made once): half the time on 2 cores.
TEST_JOBS ?= $(shell nproc)
# gtest and rostest through catkin, then the unit tests (no ROS master); catkin_make
# run_tests exits 0 even when tests fail, so catkin_test_results is the verdict.
# The rostests run ROSTEST_JOBS at a time (each rostest has a master of its own on a
# free port): with playback in lockstep none depends on the machine keeping up, and two
# at a time passed beside two CPU hogs, in 6 minutes instead of 9 (2026-12-20).
ROSTEST_JOBS ?= 2
test: bags
	@rm -f $(WS)/.pytest_failed
	@$(STEP) "test: catkin_make run_tests (gtest, rostest)" $(WS)/run_tests.log \
	  sh -c "cd $(WS) && $(CATKIN) run_tests $(CATKIN_ARGS) -j$(ROSTEST_JOBS) -l$$(( 8 * $(ROSTEST_JOBS) ))"
	$(ROSENV) $(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile test/unit \
	  --junitxml=$(WS)/build/test_results/subt_scoring/pytest-unit.xml || touch $(WS)/.pytest_failed
	$(ROSENV) $(PY) -m pytest -q test/workspace \
	  --junitxml=$(WS)/build/test_results/subt_scoring/pytest-workspace.xml || touch $(WS)/.pytest_failed
	@cd $(WS) && { catkin_test_results --verbose build/test_results > $(WS)/test_results.txt 2>&1 \
	    && rc=0 || rc=$$?; \
	  [ ! -e $(WS)/.pytest_failed ] || rc=1; \
	  $(PY) $(ROOT)/test/summarize_results.py build/test_results || rc=1; exit $$rc; }

unit: bags
	$(ROSENV) $(PY) -m pytest -q test/unit

# The three ways the package is built (test/workspace): the private .ws's install space,
# and a clean clone in a temporary catkin workspace with /usr/bin/python3 and Debian's
# packages only, built as the README says, used from devel and from its install space.
workspace: bags
	$(ROSENV) $(PY) -m pytest -q test/workspace

# The property-based tests of the parsers and of the subt_score CLI, and the damaged
# copies of ROS 1 and ROS 2 bags and of point cloud files, at full strength (make test
# runs 300 inputs each).
fuzz: bags
	$(ROSENV) SUBT_FUZZ_EXAMPLES=10000 $(PY) -m pytest -q test/unit/test_fuzz_formats.py \
	  test/unit/test_fuzz_cli.py --hypothesis-show-statistics
	$(ROSENV) SUBT_FUZZ_EXAMPLES=10000 $(PY) -m pytest -q test/unit/test_tf_source.py \
	  test/unit/test_rosbag2.py test/unit/test_cloud_io.py -k damaged

# The demo: the course-realistic SR run (10 minutes of bag) played twice through
# roslaunch, odometry only and with the run's SLAM-like estimate (slam_replay), and
# the LiDAR run with KISS-ICP and GenZ-ICP as the SLAM (and its odometry row, offline);
# then every run's plot (its path from the results) and Table I with every row. It
# prints a line per step and per run, not roslaunch's output (that goes to the logs it
# names). RVIZ=1 plays the SLAM run at 1x with rviz open.
DEMO_RUN := sr_B_loop
DEMO_BAG := $(ROOT)/artifacts/$(DEMO_RUN).bag
# The LiDAR run, for the KISS-ICP row (a real third-party SLAM through the same pipeline).
LIDAR_BAG := $(ROOT)/artifacts/sr_lidar.bag
LIDAR_TOPIC := /chinook/ouster/points
# The LiDAR rows' maps: the scans placed by each system's TF, scored against the SR
# course's surveyed-cloud stand-in (map_scoring online, subt_score offline), the map kept
# for the Fig. 6 picture.
SR_CLOUD := $(ROOT)/artifacts/sr_course_cloud.pcd
demo_map = map_topic:=$(LIDAR_TOPIC) ground_truth_cloud:=$(SR_CLOUD) \
  map_export:=$(RESULTS)/sr_lidar_$(1).map.pcd

# $(call demo_play,RUN,ALGORITHM,RATE,NAME,score.launch args): one line saying what plays,
# roslaunch's own output in $(RESULTS)/demo_NAME.log (its tail printed when it fails).
# The results are $(RESULTS)/RUN_NAME.json.
# Every demo run has a ROS master of its own on a free port: a roscore already running
# on 11311 (your robot's, another playback's) is neither joined nor disturbed.
FREE_PORT := $(PY) -c 'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])'
demo_play = echo "$(1), $(2): playing at $(3)x (log: $(RESULTS)/demo_$(4).log)"; \
  port=$$($(FREE_PORT)); $(ROSENV) ROS_MASTER_URI=http://localhost:$$port \
  roslaunch -p $$port subt_scoring score.launch rate:=$(3) algorithm:=$(2) \
  results:=$(RESULTS)/$(1)_$(4).json $(5) > $(RESULTS)/demo_$(4).log 2>&1 \
  || { tail -n 40 $(RESULTS)/demo_$(4).log; echo "$(1), $(2): failed (log: $(RESULTS)/demo_$(4).log)"; exit 1; }

# The demo's two bags, by their targets in CMakeLists.txt (regenerated when their
# generator changes).
.PHONY: demo-bags
demo-bags: build
	@$(call make_bags,sample_run_$(DEMO_RUN) sample_run_sr_lidar course_cloud_sr)

ifeq ($(RVIZ),1)
demo: demo-bags
	mkdir -p $(RESULTS)
	port=$$($(FREE_PORT)); $(ROSENV) ROS_MASTER_URI=http://localhost:$$port roslaunch -p $$port \
	  subt_scoring score.launch bag:=$(DEMO_BAG) slam:=replay rate:=1 rviz:=true \
	  algorithm:=SLAM-like results:=$(RESULTS)/$(DEMO_RUN)_slam.json
else
demo: demo-bags
	@mkdir -p $(RESULTS)
	@$(call demo_play,$(DEMO_RUN),Odometry,$(RATE),odometry,bag:=$(DEMO_BAG) odom_only:=true)
	@$(call demo_play,$(DEMO_RUN),SLAM-like,$(RATE),slam,bag:=$(DEMO_BAG) slam:=replay)
	@$(call demo_play,sr_lidar,KISS-ICP,3,kiss_icp,bag:=$(LIDAR_BAG) slam:=kiss_icp $(call demo_map,kiss_icp))
	@$(call demo_play,sr_lidar,GenZ-ICP,2,genz_icp,bag:=$(LIDAR_BAG) slam:=genz_icp $(call demo_map,genz_icp))
	@echo "sr_lidar, Odometry: scoring offline (subt_score score, log: $(RESULTS)/demo_sr_lidar_odometry.log)"
	@$(ROSENV) rosrun subt_scoring subt_score score --bag $(LIDAR_BAG) --odom-only \
	  --ground-truth ground_truth/gt_sr_B.txt --fiducials ground_truth/fiducials_sr.txt \
	  --artifacts artifacts/sr_lidar.bag.artifacts --json $(RESULTS)/sr_lidar_odometry.json \
	  --ground-truth-cloud $(SR_CLOUD) --scans-bag $(LIDAR_BAG) --scan-topic $(LIDAR_TOPIC) \
	  --plot $(RESULTS)/sr_lidar_odometry_map.png > $(RESULTS)/demo_sr_lidar_odometry.log 2>&1 \
	  || { tail -n 40 $(RESULTS)/demo_sr_lidar_odometry.log; exit 1; }
	@echo "plots: every run's map with its path, and the LiDAR rows' Fig. 6 ($(RESULTS)/*.png)"
	@for r in $(DEMO_RUN)_odometry $(DEMO_RUN)_slam sr_lidar_odometry sr_lidar_kiss_icp \
	    sr_lidar_genz_icp; do $(ROSENV) rosrun subt_scoring subt_score plot \
	  $(RESULTS)/$$r.json --ground-truth ground_truth/gt_sr_B.txt \
	  --fiducials ground_truth/fiducials_sr.txt -o $(RESULTS)/$$r.png > /dev/null; done
	@for a in kiss_icp genz_icp; do $(ROSENV) rosrun subt_scoring subt_score map \
	  --cloud-file $(RESULTS)/sr_lidar_$${a}.map.pcd --cloud-frame darpa --ground-truth-cloud $(SR_CLOUD) \
	  --ground-truth ground_truth/gt_sr_B.txt --plot $(RESULTS)/sr_lidar_$${a}_map.png > /dev/null; done
	@echo; echo "Table I (results, plots and logs in $(RESULTS)/):"; echo
	@$(ROSENV) rosrun subt_scoring subt_score table $(RESULTS)/$(DEMO_RUN)_odometry.json=Odometry \
	  $(RESULTS)/$(DEMO_RUN)_slam.json=SLAM-like $(RESULTS)/sr_lidar_odometry.json=Odometry \
	  $(RESULTS)/sr_lidar_kiss_icp.json=KISS-ICP $(RESULTS)/sr_lidar_genz_icp.json=GenZ-ICP
endif

# The README's sweep: the sample runs x (Odometry, SLAM-like, KISS-ICP, GenZ-ICP), every
# cell a real-time playback in its own ROS master (examples/sweep.yaml; JOBS cells at
# once, default 2), into $(RESULTS)/sweep.
JOBS ?= 2
EX_BAG := $(ROOT)/artifacts/ex_B_drifts.bag
$(EX_BAG): | build
	@$(STEP) "bags: artifacts/ex_B_drifts.bag" $(WS)/bags.log bash -c "$(ROSENV) \
	  $(PY) scripts/make_sample_run --run ex_B_drifts --out-dir artifacts --bag-only"

sweep: build $(EX_BAG)
	@$(call make_bags,sample_run sample_run_sr_B_loop sample_run_sr_lidar)
	$(ROSENV) $(PY) scripts/subt_score sweep examples/sweep.yaml --jobs $(JOBS) --out $(RESULTS)/sweep

clean:
	rm -rf $(WS) $(RESULTS)

# evo in its own venv for bench_evo.py (pinned in requirements-evo.txt). A failed
# install (no package registry) is not a failed bench: the reason is kept in
# .venv-evo/unavailable, bench_evo.py prints it, and the next `make bench` tries again.
EVO_VENV := $(ROOT)/.venv-evo
.PHONY: evo-venv
evo-venv: | system
	@if [ ! -e $(EVO_VENV)/.installed ] || [ requirements-evo.txt -nt $(EVO_VENV)/.installed ]; then \
	  rm -rf $(EVO_VENV); /usr/bin/python3 -m venv --system-site-packages $(EVO_VENV); \
	  if $(EVO_VENV)/bin/python3 -m pip install -q --disable-pip-version-check \
	      -r requirements-evo.txt > $(EVO_VENV)/install.log 2>&1; then touch $(EVO_VENV)/.installed; \
	  else echo "pip install -r requirements-evo.txt failed: $$(grep -E 'ERROR|error' \
	      $(EVO_VENV)/install.log | tail -n 1)" > $(EVO_VENV)/unavailable; \
	    cat $(EVO_VENV)/unavailable; fi; \
	fi

# KISS-SLAM (kiss_slam_node, slam:=kiss_slam) in its own venv (requirements-slam.txt,
# git-ignored): it pulls numpy 2 and open3d (487 MB of downloads, 1.5 GB installed).
SLAM_VENV := $(ROOT)/.venv-slam
.PHONY: slam-venv
slam-venv: | system
	@if [ ! -e $(SLAM_VENV)/.installed ] || [ requirements-slam.txt -nt $(SLAM_VENV)/.installed ]; then \
	  rm -rf $(SLAM_VENV); /usr/bin/python3 -m venv --system-site-packages $(SLAM_VENV); \
	  echo "Installing KISS-SLAM into .venv-slam (about 490 MB of downloads)"; \
	  $(SLAM_VENV)/bin/python3 -m pip install -q --disable-pip-version-check \
	    -r requirements-slam.txt > $(SLAM_VENV)/install.log 2>&1 \
	    || { tail -n 5 $(SLAM_VENV)/install.log; exit 1; }; \
	  touch $(SLAM_VENV)/.installed; \
	fi

# The heavier LiDAR tests, out of `make test` (its budget): GenZ-ICP on sr_lidar
# (sample_run_genz_icp.test, about 1.5 minutes) and KISS-SLAM's loop closure on the loop
# run (sample_run_kiss_slam.test, about 2 minutes), which needs .venv-slam and the loop
# run's bag (sr_lidar_loop, 180 s with a simulated Ouster, 204 MB, generated here the
# first time in about 3 minutes); then test/slam: the KISS-ICP and GenZ-ICP cells on sr_lidar
# quiet and beside two CPU hogs give the same Table I numbers and report positions.
LOOP_BAG := $(ROOT)/artifacts/sr_lidar_loop.bag
$(LOOP_BAG): | build
	@$(STEP) "bags: artifacts/sr_lidar_loop.bag (about 3 minutes)" $(WS)/bags.log bash -c "$(ROSENV) \
	  $(PY) scripts/make_lidar_run --run sr_lidar_loop --out-dir artifacts --bag-only"

SLAM_TESTS := sample_run_genz_icp sample_run_kiss_slam
test-slam: build slam-venv $(LOOP_BAG)
	@$(call make_bags,sample_run_sr_lidar)
	@rc=0; for t in $(SLAM_TESTS); do start=$$(date +%s); \
	  if $(ROSENV) rostest --text subt_scoring $$t.test > $(WS)/$$t.log 2>&1; then \
	    echo "$$t: passed ($$(( $$(date +%s) - start )) s)"; \
	  else rc=1; grep -E "FAILURE|ERROR|RESULT" $(WS)/$$t.log | tail -n 20; \
	    echo "$$t: FAILED (see $(WS)/$$t.log)"; fi; done; \
	start=$$(date +%s); \
	if $(ROSENV) $(PY) -m pytest -q test/slam > $(WS)/test_slam_reproducible.log 2>&1; then \
	  echo "test/slam (KISS-ICP and GenZ-ICP quiet and beside two CPU hogs): passed ($$(( $$(date +%s) - start )) s)"; \
	else rc=1; tail -n 30 $(WS)/test_slam_reproducible.log; \
	  echo "test/slam: FAILED (see $(WS)/test_slam_reproducible.log)"; fi; \
	echo "make test-slam: $$([ $$rc = 0 ] && echo passed || echo failed)"; exit $$rc

# One rostest again and again, as flaky tests are judged (doc/testing.md):
#   make test-repeat TEST=faults_loop N=10 [HOGS=2] [ONE_CORE=1]
# runs TEST.test N times in a row beside HOGS CPU hogs (default 0), or with ONE_CORE=1 on
# core 0 only beside one hog, a line a run, stopping at the first failure.
N ?= 10
HOGS ?= 0
ONE_CORE ?= 0
.PHONY: test-repeat
test-repeat: bags
	@[ -n "$(TEST)" ] || { echo "usage: make test-repeat TEST=<rostest name, e.g. faults_loop> [N=10] [HOGS=2] [ONE_CORE=1]"; exit 2; }
	@$(ROSENV) bash test/repeat_rostest.sh $(TEST) $(N) $(HOGS) $(ONE_CORE) $(WS)/test_repeat

# The pip install beside the catkin build, for the benchmarks that compare them
# (bench_heavy_bag, bench_cli_start): this checkout installed by pip into a venv without
# system site packages, with nothing but PATH and HOME (README "Without ROS"), made again
# when a file the wheel is built from changes. A failed install (no package registry) is
# not a failed bench: the benchmarks then say the pip install was not measured.
PIP_VENV := $(WS)/pip/venv
PIP_SOURCES := $(shell git ls-files pyproject.toml package.xml pip cpp src/subt_scoring ground_truth 2>/dev/null)
.PHONY: pip-venv
pip-venv: $(PIP_VENV)/.installed
$(PIP_VENV)/.installed: $(PIP_SOURCES) | system
	@mkdir -p $(WS)/logs $(WS)/pip; echo "pip-venv: pip install . into $(PIP_VENV) (log: $(WS)/logs/pip-venv.log)"; \
	if { rm -rf $(PIP_VENV) && /usr/bin/python3 -m venv $(PIP_VENV) && env -i PATH=/usr/bin:/bin HOME=$(WS)/pip \
	     PIP_CACHE_DIR=$(WS)/pip/cache PIP_DISABLE_PIP_VERSION_CHECK=1 $(PIP_VENV)/bin/pip install $(ROOT); } \
	     > $(WS)/logs/pip-venv.log 2>&1; then touch $@; \
	else tail -n 5 $(WS)/logs/pip-venv.log; echo "pip-venv: failed; the benchmarks run without it"; fi

# Benchmarks: every plain script under bench/, run with the workspace sourced; each
# prints its measurements side by side. Non-zero when one of them fails.
.PHONY: bench
bench: bags evo-venv pip-venv
	@rc=0; for f in bench/*.py; do echo "== $$f"; $(ROSENV) $(PY) $$f || rc=1; done; exit $$rc
