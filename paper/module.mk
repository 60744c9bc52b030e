# paper/: reproduction campaign of Enemark & Santos, J. Sound Vib. 369 (2016) 29-49 (issue 7).
#
#   make paper        the whole campaign: Figs. 6, 7, 8, 9-10, 12, 14, Table 3 and the
#                     speed-scheduled temperature, in software in the loop / on the offline
#                     plant (2 jobs), judged against the paper -> $(PAPER_OUT)/report.html,
#                     campaign.json and the summary table on stdout. Runs paper-hb (its
#                     sweeps are Table 3's) and paper-schedule (the planner's tables) first.
#                     Also one ramp-up over the HIL rig (scripts/hil/run --rig: host vcan or
#                     the VM, ~2 min), the issue's representative subset; PAPER_HIL=0 skips
#                     it (then reported as pending). PAPER_STRICT=1 exits 1 if a check failed.
#
# The frequency-domain part (paper section 5.1, Fig. 11):
#
#   make paper-hb     harmonic balance (rig_host.harmonic_balance) against stepped up/down
#                     sweeps of the C plant for SMA 30/50/70 degC, SMA 50 degC without the
#                     cubic PMB terms and steel; writes $(PAPER_HB_OUT)/summary.md, summary.json,
#                     fig11_<case>.png, hb_<case>.json/png (about 2-3 min on 2 cores)
#   make paper-schedule  speed -> chamber set-point tables (rig_host.schedule_planner) for the
#                     25 s and 50 s ramp-ups 0-20 Hz -> $(PAPER_SCHED_OUT)/ramp{25,50}/
#   make bench-identify  speed-up of 2 Dask workers over 1 on an identification batch and
#                     the tasks per second (a benchmark, not a test)
#   make twin         refit the rig's twin (rig identify on hil_plant/configs/experiment) into
#                     hil_plant/configs/{steel,sma}_rig.cfg and out/identify/report.html
#   make bench-hb     speed-up of continuation over time-domain sweeps (prints the ratio;
#                     a benchmark, not a test)
#
# Both use the plant's SMA complex-modulus tool to build the table the harmonic balance
# interpolates, so the two methods share one SMA law.

# The simulations run as tasks on Dask (rig_host.tasks): an embedded 2-worker cluster on
# 127.0.0.1, or PAPER_SCHEDULER=tcp://HOST:PORT for a running scheduler and its workers.
PAPER_WORKERS   ?= 2
PAPER_SCHEDULER ?=
PAPER_ENGINE    := --workers $(PAPER_WORKERS) $(if $(PAPER_SCHEDULER),--scheduler $(PAPER_SCHEDULER))

PAPER_HB_OUT   ?= out/paper/hb
PAPER_HB_BENCH ?= out/paper/hb_bench
PAPER_HB_CASES ?= sma:30,sma:50,sma:70,sma:50:nocubic,steel:25

.PHONY: paper-hb paper-hb-quick bench-hb bench-identify twin

## paper-hb: harmonic balance vs time-domain sweeps (paper Fig. 11) -> out/paper/hb/summary.md
paper-hb: $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus | $(BOOTSTRAP_STAMP)
	@$(PYTHON) paper/scripts/hb_fig11.py --sim $(B)/hil_plant_sim \
	    --modulus-tool $(B)/hil_plant_sma_modulus --out $(PAPER_HB_OUT) \
	    --cases $(PAPER_HB_CASES) $(PAPER_ENGINE)

## paper-hb-quick: the same with coarse, short sweeps (smoke run, ~20 s)
paper-hb-quick: $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus | $(BOOTSTRAP_STAMP)
	@$(PYTHON) paper/scripts/hb_fig11.py --sim $(B)/hil_plant_sim \
	    --modulus-tool $(B)/hil_plant_sma_modulus --out $(PAPER_HB_OUT)-quick \
	    --cases sma:50,steel:25 --quick $(PAPER_ENGINE)

## bench-identify: speed-up of 2 Dask workers over 1 on an identification batch (not a test)
bench-identify: $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus | $(BOOTSTRAP_STAMP)
	@$(PYTHON) -m rig_host.identify.bench --out out/identify/bench.json

TWIN_EXPERIMENT := hil_plant/configs/experiment
TWIN_CONFIGS    := hil_plant/configs
TWIN_FIT = .venv/bin/rig identify --peaks $(TWIN_EXPERIMENT)/peaks.csv \
	    --release $(TWIN_EXPERIMENT)/release.csv \
	    --start $(TWIN_CONFIGS)/steel_rig.cfg --start $(TWIN_CONFIGS)/sma_rig.cfg \
	    --config-dir $(TWIN_CONFIGS) $(PAPER_ENGINE)
## twin: refit the rig's twin to the paper's rig from the committed one (the configs' last
##       stage) -> hil_plant/configs/*_rig.cfg, out/identify/report.html (minutes)
twin: $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus | $(BOOTSTRAP_STAMP)
	@nice -n 10 $(TWIN_FIT) --fit @all,@sma-soft,@sma-knee --goal-norm 8 --out out/identify \
	    --markdown docs/TWIN.md

## bench-hb: speed-up of continuation over time simulation (not a test)
bench-hb: $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus | $(BOOTSTRAP_STAMP)
	@$(PYTHON) paper/scripts/hb_bench.py --sim $(B)/hil_plant_sim \
	    --modulus-tool $(B)/hil_plant_sma_modulus --out $(PAPER_HB_BENCH)

# ---- speed-scheduled SMA temperature (issue 7, host side) ----
PAPER_SCHED_OUT ?= out/paper/schedule
# critical speeds of the SMA configuration at 30..70 degC (paper Table 3)
PAPER_SCHED_CHECK ?= 6.1,6.6,7.0,7.1,7.5,8.1,12.8,12.9,13.3,13.4
.PHONY: paper-schedule
## paper-schedule: speed -> chamber set-point tables for the 25 s and 50 s ramp-ups 0-20 Hz
paper-schedule: $(B)/hil_plant_sma_modulus $(B)/rig_sil | $(BOOTSTRAP_STAMP)
	@for d in 25 50; do \
	    $(PYTHON) -m rig_host.schedule_planner --ramp-hz 0:20:$$d --sil $(B)/rig_sil \
	        --out $(PAPER_SCHED_OUT)/ramp$$d --check-speeds-hz $(PAPER_SCHED_CHECK) || exit 1; \
	done

# ---- the campaign (issue 7, "Reproduce") ----
PAPER_OUT    ?= out/paper
PAPER_HIL    ?= 1
PAPER_STRICT ?= 0
PAPER_HIL_BINS := $(if $(filter 1,$(PAPER_HIL)),$(B)/hil_plant $(B)/rig_ctrl)
.PHONY: paper paper-quick
## paper: the paper's figures on the rig, judged against it -> out/paper/report.html
paper: paper-hb paper-schedule $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus $(B)/rig_sil $(PAPER_HIL_BINS) | $(BOOTSTRAP_STAMP)
	@$(PYTHON) paper/scripts/campaign.py --sim $(B)/hil_plant_sim --sil $(B)/rig_sil \
	    --hb-dir $(PAPER_HB_OUT) --schedule-dir $(PAPER_SCHED_OUT) --twin-dir $(TWIN_CONFIGS) \
	    --out $(PAPER_OUT) $(PAPER_ENGINE) \
	    $(if $(filter 1,$(PAPER_HIL)),--hil) $(if $(filter 1,$(PAPER_STRICT)),--strict)

## paper-quick: the campaign's pipeline on tiny durations (seconds; what the pytest runs)
paper-quick: $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus $(B)/rig_sil | $(BOOTSTRAP_STAMP)
	@$(PYTHON) paper/scripts/campaign.py --sim $(B)/hil_plant_sim --sil $(B)/rig_sil \
	    --out $(PAPER_OUT)-quick --quick $(PAPER_ENGINE)

# sources for the format and lint checks
PY_SOURCE_DIRS += paper
