# Front door of the toolkit: every stage and check is one target here.
BUILD ?= build
JOBS  ?= $(shell nproc)
FUNCO := $(BUILD)/funco
DATA  ?=
CACHE ?= cache
RUN   := $(FUNCO) --cache $(CACHE) $(if $(DATA),--data $(DATA),)
# The committed checkpoint: what `make train` installs, `generate`/`model-eval` use, `train-union` fine-tunes.
MODEL_CKPT := models/checkpoints/funco_cpu.ckpt
# $(call comma_list,a b c) -> a,b,c: the file lists that `funco` options take.
comma := ,
comma_list = $(subst $() ,$(comma),$(strip $(1)))

.PHONY: all deps configure build test test-asan fuzz demo hands objects vqvae grasps grasps-refilter heldout grasps-stats grasps-robust baseline model-eval train train-union train-valid generate targets eval agreement agreement-set report bench paper paper-report clean

all: build

deps:
	bash .ci/deps.sh

# NATIVE=OFF: a portable build (the compiler's default x86-64; CMakeLists.txt, FUNCO_NATIVE) in a fresh BUILD.
NATIVE ?= ON
$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DFUNCO_NATIVE=$(NATIVE)

configure: $(BUILD)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS) --timeout 900

# The sanitizer build (docs/formats.md, "Sanitizers"): g++ with ASan and UBSan (-O1, asserts on) in ASAN_BUILD, and
# the tests of ASAN_AREAS (tests/<area>, the areas whose libraries build fast) plus the fuzz replays, failing on the
# first report. detect_leaks=0: OpenBLAS, OpenMP and Open MPI keep per-thread and global allocations to exit.
ASAN_BUILD   ?= build-asan
ASAN_AREAS   ?= core data nn dist
ASAN_OPTIONS_ALL  := halt_on_error=1:abort_on_error=1:detect_leaks=0
UBSAN_OPTIONS_ALL := halt_on_error=1:abort_on_error=1:print_stacktrace=1
$(ASAN_BUILD)/CMakeCache.txt:
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=Debug -DFUNCO_SANITIZE=address,undefined
test-asan: deps $(ASAN_BUILD)/CMakeCache.txt
	ASAN_OPTIONS=$(ASAN_OPTIONS_ALL) cmake --build $(ASAN_BUILD) -j$(JOBS) --target $(ASAN_AREAS:%=test_%) $(FUZZ_READERS:%=fuzz_replay_%)
	cd $(ASAN_BUILD) && ASAN_OPTIONS=$(ASAN_OPTIONS_ALL) UBSAN_OPTIONS=$(UBSAN_OPTIONS_ALL) \
	  ctest --output-on-failure -j$(JOBS) --timeout 900 -L '^($(subst $() ,|,$(strip $(ASAN_AREAS) fuzz)))$$'

# Fuzzing (tests/fuzz, docs/formats.md "Fuzzing"): the libFuzzer target of each reader, built by clang with ASan and
# UBSan in FUZZ_BUILD, each run FUZZ_S seconds; `make test` runs their deterministic replays instead.
FUZZ_S       ?= 60
FUZZ_BUILD   ?= build-fuzz
FUZZ_READERS ?= csv jsonl fgs pt checkpoint annotation manifest
$(FUZZ_BUILD)/CMakeCache.txt:
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=Debug -DFUNCO_SANITIZE=address,undefined -DFUNCO_FUZZ=ON
fuzz:
	bash .ci/deps.sh --fuzz
	$(MAKE) $(FUZZ_BUILD)/CMakeCache.txt
	cmake --build $(FUZZ_BUILD) -j$(JOBS) --target $(FUZZ_READERS:%=fuzz_%)
	bash tests/fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_S) $(FUZZ_READERS)

demo: build
	$(RUN) demo --out out/demo

hands: build
	$(RUN) hands --all

objects: build
	$(RUN) objects --all

# The frozen object encoder: trains on the train objects (cached) and installs models/checkpoints/vqvae.ckpt.
VQ_EPOCHS ?= 40
vqvae: build objects
	$(RUN) vqvae --epochs $(VQ_EPOCHS) --install

# The committed training set: synthesise + filter per hand x object; resumes where it stopped (each round of
# candidates is cached, and a fresh clone starts from the committed set's per-pair state), so `make grasps` after an
# interruption, or with a larger target, only runs what is missing. A first pass brings every object to
# GRASP_FIRST_PASS per hand (object coverage early), the second to the per-hand targets: the issue's counts
# (3,700 / 6,000 / 4,000) over 46 objects, raised because pairs with a low survival rate stop at
# GRASP_MAX_CANDIDATES short of the target.
GRASP_FIRST_PASS ?= 30
GRASP_TARGETS    ?= --hand-target allegro=84 --hand-target barrett=140 --hand-target shadowhand=100
GRASP_MAX_CANDIDATES ?= 800
GRASP_SET        ?= datasets/synthesised/train.fgs
GRASP_BUILD      := $(RUN) grasps --build --max-candidates $(GRASP_MAX_CANDIDATES)
grasps: build objects
	$(GRASP_BUILD) --target $(GRASP_FIRST_PASS) --out $(GRASP_SET)
	$(GRASP_BUILD) $(GRASP_TARGETS) --out $(GRASP_SET)

# Once after a simulator change: re-filter GRASP_SET and HELDOUT_SET under the current simulator (resumable), then
# top them up to their targets as `make grasps` and `make heldout` do. The re-filtered pairs carry their counters over, so the new rounds are new
# candidates, and each pair records the key of the run it came from (carried_from, docs/synthesis.md).
GRASP_REFILTERED ?= out/refilter/train.fgs
HELDOUT_REFILTERED ?= out/refilter/heldout.fgs
$(GRASP_REFILTERED): | build objects
	$(RUN) grasps --filter $(GRASP_SET) --out $@
$(HELDOUT_REFILTERED): | build objects
	$(RUN) grasps --filter $(HELDOUT_SET) --out $@
grasps-refilter: $(GRASP_REFILTERED) $(HELDOUT_REFILTERED)
	$(GRASP_BUILD) --split validate --target 4 --round 12 --resume-from $(HELDOUT_REFILTERED) --out $(HELDOUT_SET)
	$(GRASP_BUILD) --target $(GRASP_FIRST_PASS) --resume-from $(GRASP_REFILTERED) --out $(GRASP_SET)
	$(GRASP_BUILD) $(GRASP_TARGETS) --out $(GRASP_SET)

# Filtered grasps of the seen hands on the held-out objects: only the validation loss of `make train` uses them.
HELDOUT_SET ?= datasets/synthesised/heldout.fgs
heldout: build objects
	$(GRASP_BUILD) --split validate --target 4 --round 12 --out $(HELDOUT_SET)

grasps-stats: build
	$(RUN) grasps --stats --file $(GRASP_SET)

# The robust training set: the grasps of GRASP_SET that also hold with the wrist moved ROBUST_WRIST in ROBUST_TRIALS
# random directions (docs/log.md, session 11: 45 % of them; they hold at 83 % under a fresh 2 mm move, the whole
# set at 67 %). One committed file per seen hand, because the simulation takes about 3 h on two cores: the target
# makes only the hands whose file is missing (delete ROBUST_DIR after changing GRASP_SET), each resuming from its
# committed HAND.partial.fgs when a run was stopped, then merges them into ROBUST_SET for
# `make train TRAIN_GRASPS=$(ROBUST_SET)` (session 13: from scratch on it alone, worse than the full set); the
# committed checkpoint uses them through `make train-union` (sessions 14-19).
ROBUST_WRIST  ?= 0.002
ROBUST_TRIALS ?= 2
ROBUST_DIR    ?= datasets/synthesised/robust
ROBUST_SET    ?= out/train_robust.fgs
SEEN_HANDS    := $(shell sed -n 's/^seen: *\[\(.*\)\]/\1/p' datasets/hand_split.yaml | tr -d ,)
ROBUST_PARTS  := $(SEEN_HANDS:%=$(ROBUST_DIR)/%.fgs)
$(ROBUST_PARTS): $(ROBUST_DIR)/%.fgs: | $(GRASP_SET) build objects
	$(RUN) grasps --filter $(GRASP_SET) --hands $* --robust-wrist $(ROBUST_WRIST) --robust-trials $(ROBUST_TRIALS) --out $@
grasps-robust: $(ROBUST_PARTS)
	$(RUN) grasps --merge $(call comma_list,$(ROBUST_PARTS)) --out $(ROBUST_SET)

# Trains the `cpu` model (one engine thread: see docs/model.md) from scratch on the training set plus the held-out
# grasps (the validation loss), keeping every epoch's weights (DIR/epoch_NNN.ckpt, for `make model-eval CKPT=...`
# and `funco train --average`), and installs models/checkpoints/funco_cpu.ckpt: the last epoch, or with AVERAGE="6 7 8"
# the mean weights of those epochs (configs/cpu_long.json: 40 epochs when EPOCHS is not given); rerunning resumes
# from DIR/last.ckpt. The committed checkpoint is `make train EPOCHS=9 AVERAGE="6 7 8 9"`, then `make train-union`,
# then `make train-valid`.
TRAIN_GRASPS ?= $(GRASP_SET)
TRAIN_DIR    ?= out/train/cpu
EPOCHS       ?=
# TRAIN_CONFIG=configs/cpu_ema.json also keeps a moving average of the weights (DIR/epoch_NNN.ema.ckpt), and without
# AVERAGE that average is what gets installed.
# TRAIN_INIT=models/checkpoints/funco_cpu.ckpt warm-starts a new TRAIN_DIR from the committed weights
# (TRAIN_CONFIG=configs/cpu_finetune.json: the lower learning rate used for that).
TRAIN_INIT   ?=
# MPI=N trains on N processes (mpirun -np N; docs/scaling.md: shards of the same global batch, the same result as
# one process to float rounding); MPIRUN_FLAGS adds mpirun's own options, e.g. --hostfile hosts --oversubscribe.
MPI          ?=
MPIRUN_FLAGS ?=
MPIRUN       := $(if $(MPI),mpirun $(MPIRUN_FLAGS) -np $(MPI),)
TRAIN_CONFIG ?= configs/cpu_long.json
AVERAGE      ?=
AVERAGE_CKPTS = $(call comma_list,$(foreach e,$(AVERAGE),$(TRAIN_DIR)/epoch_$(shell printf %03d $(e)).ckpt))
# Ablations (docs/model.md, "Ablations"): TRAIN_FLAGS="--no-fpa" and/or "--no-cfa" train on hands built without
# functional part / canonical frame alignment, e.g. `make train TRAIN_FLAGS=--no-fpa TRAIN_DIR=out/train/nofpa`.
# The result is installed as TRAIN_MODEL: the committed checkpoint without TRAIN_FLAGS, else TRAIN_DIR/model.ckpt
# (an ablation never replaces it); `make model-eval CKPT=out/train/nofpa/model.ckpt` evaluates it.
TRAIN_FLAGS  ?=
TRAIN_MODEL  ?= $(if $(strip $(TRAIN_FLAGS)),$(TRAIN_DIR)/model.ckpt,$(MODEL_CKPT))
train: build
	@mkdir -p $(TRAIN_DIR)
	$(RUN) grasps --merge $(TRAIN_GRASPS),$(HELDOUT_SET) --out $(TRAIN_DIR)/grasps.fgs
	$(MPIRUN) $(RUN) --jobs 1 train --config $(TRAIN_CONFIG) --grasps $(TRAIN_DIR)/grasps.fgs --out $(TRAIN_DIR) --keep-epochs $(if $(EPOCHS),--epochs $(EPOCHS),) $(if $(TRAIN_INIT),--init $(TRAIN_INIT),) $(TRAIN_FLAGS)
	$(FUNCO) train $(if $(AVERAGE),--average $(AVERAGE_CKPTS),--out $(TRAIN_DIR)) --export $(TRAIN_MODEL)
	cp $(TRAIN_DIR)/loss.csv $(TRAIN_MODEL:.ckpt=.loss.csv)

# The committed checkpoint's second step (docs/log.md, sessions 14-19): one fine-tune of the installed weights per
# entry of UNION_CONFIGS on the full set with its robust grasps a second time (UNION_GRASPS, 21,831 grasps), each in
# UNION_DIR/roundN, installing the mean weights of its epochs before the next round starts from them. An entry is a
# config file, with :EPOCHS when the round is not 3 epochs: two rounds at configs/cpu_polish.json's constant 2e-4, one
# at configs/cpu_polish_low.json's 5e-5, one at 5e-5 with a ten times heavier contact loss
# (configs/cpu_polish_contact.json, lambda_c 1.0), then one epoch each with it thirty and a hundred times heavier
# (configs/cpu_polish_contact3.json and cpu_polish_contact10.json, lambda_c 3 and 10). It starts from
# models/checkpoints/funco_cpu.ckpt, so run it once, right after `make train`; rerunning resumes (finished rounds
# only re-install their result).
UNION_GRASPS  = $(call comma_list,$(GRASP_SET) $(ROBUST_PARTS))
UNION_DIR     ?= out/train/union
UNION_CONFIGS ?= configs/cpu_polish.json configs/cpu_polish.json configs/cpu_polish_low.json \
                 configs/cpu_polish_contact.json configs/cpu_polish_contact3.json:1 configs/cpu_polish_contact10.json:1
train-union: $(ROBUST_PARTS)
	round=0; for entry in $(UNION_CONFIGS); do round=$$((round + 1)); \
	  config=$${entry%%:*}; epochs=3; case $$entry in *:*) epochs=$${entry##*:};; esac; \
	  $(MAKE) train TRAIN_GRASPS=$(UNION_GRASPS) TRAIN_DIR=$(UNION_DIR)/round$$round TRAIN_CONFIG=$$config \
	    TRAIN_INIT=$(MODEL_CKPT) EPOCHS=$$epochs AVERAGE="$$(seq -s ' ' $$epochs)" || exit 1; \
	done

# The committed checkpoint's third step (issue #28, docs/log.md, session 22): one fine-tune of the installed weights
# on the training set re-filtered under the validity rule (simulator 4, make grasps-refilter), at configs/cpu_finetune.json
# for VALID_EPOCHS epochs, installing the last (or the mean weights of VALID_AVERAGE="5 6 7"). Run it once, right
# after `make train-union`.
VALID_DIR     ?= out/train/valid
VALID_EPOCHS  ?= 3
VALID_AVERAGE ?=
train-valid: build
	$(MAKE) train TRAIN_DIR=$(VALID_DIR) TRAIN_CONFIG=configs/cpu_finetune.json TRAIN_INIT=$(MODEL_CKPT) \
	  EPOCHS=$(VALID_EPOCHS) AVERAGE="$(VALID_AVERAGE)"

# make generate HAND=leaphand OBJECT=ycb+lemon [N=20]
HAND   ?= allegro
OBJECT ?= shape+box
N      ?= 20
generate: build
	$(RUN) generate --hand $(HAND) --object $(OBJECT) --n $(N) --out out/generate/$(HAND).$(OBJECT).csv

# Stages that take a grasp file: make targets GRASPS=grasps.csv, make eval GRASPS=grasps.csv [MODE=filter]
GRASPS ?=
MODE   ?= validate
targets: build
	@test -n "$(GRASPS)" || { echo "usage: make targets GRASPS=FILE"; exit 2; }
	$(RUN) targets --grasps $(GRASPS)

eval: build
	@test -n "$(GRASPS)" || { echo "usage: make eval GRASPS=FILE [MODE=filter]"; exit 2; }
	$(RUN) eval --grasps $(GRASPS) --mode $(MODE) --out $(basename $(GRASPS)).eval.json

# The synthesiser as a baseline method (issue #6): BASELINE_N unfiltered candidates per hand x object for all
# annotated hands, on the train and on the held-out objects, simulated (validate mode) and reported.
BASELINE_N   ?= 5
BASELINE_DIR ?= out/baseline
baseline: build objects
	@mkdir -p $(BASELINE_DIR)
	$(RUN) grasps --candidates $(BASELINE_N) --hands all --split train --method synth-train --out $(BASELINE_DIR)/synth_train.csv
	$(RUN) grasps --candidates $(BASELINE_N) --hands all --split validate --method synth-heldout --out $(BASELINE_DIR)/synth_heldout.csv
	$(RUN) eval --grasps $(BASELINE_DIR)/synth_train.csv --out $(BASELINE_DIR)/synth_train.eval.json
	$(RUN) eval --grasps $(BASELINE_DIR)/synth_heldout.csv --out $(BASELINE_DIR)/synth_heldout.eval.json
	$(RUN) report --results $(BASELINE_DIR)/synth_train.eval.json $(BASELINE_DIR)/synth_heldout.eval.json --out $(BASELINE_DIR)/report --title "Synthesiser baseline (before filtering)"

# The checkpoint on every annotated hand x held-out object (issue #7), EVAL_N grasps per pair, simulated and
# reported next to the synthesiser's held-out row when `make baseline` has run. Rows: funco (the paper's method, IK
# only), funco_refine (the synthesiser's refinement after the IK, then cleared on the real surfaces, generate
# --refine) and funco_best (ours: --refine on three candidates per grasp and on each one's re-closing, the
# lowest-energy one kept, --best-of 3 --reclose);
# funco_clear (generate --clear) moves each grasp just out of the object.
EVAL_N   ?= 100
EVAL_DIR ?= out/model_eval
CKPT     ?= $(MODEL_CKPT)
EVAL_ROWS ?= funco funco_refine funco_best
# EVAL_ENGINES=simbody,mujoco adds the MuJoCo cross-check to every row (docs/simulation.md).
EVAL_ENGINES ?= simbody
# Checkpoint selection without the test objects: EVAL_SPLIT=train EVAL_OBJECTS="..." (docs/log.md, session 10).
EVAL_SPLIT   ?= validate
EVAL_OBJECTS ?=
funco_clear_FLAGS  := --clear
funco_refine_FLAGS := --refine
# Ours = stages/generate.hpp's ours() (--best-of 3 = kOursBestOf).
funco_best_FLAGS   := --refine --best-of 3 --reclose
model-eval: build objects
	@mkdir -p $(EVAL_DIR)
	$(foreach r,$(EVAL_ROWS),$(RUN) generate --hands all --split $(EVAL_SPLIT) $(if $(EVAL_OBJECTS),--objects $(EVAL_OBJECTS),) --n $(EVAL_N) --ckpt $(CKPT) --method funco-cpu $($(r)_FLAGS) --out $(EVAL_DIR)/$(r).csv && \
	  $(RUN) eval --grasps $(EVAL_DIR)/$(r).csv --engines $(EVAL_ENGINES) --out $(EVAL_DIR)/$(r).eval.json && ) true
	$(RUN) report --results $(foreach r,$(EVAL_ROWS),$(EVAL_DIR)/$(r).eval.json) $(if $(filter validate,$(EVAL_SPLIT)),$(wildcard $(BASELINE_DIR)/synth_heldout.eval.json),) --out $(EVAL_DIR)/report --renders 6 --title "FunCo (cpu checkpoint) on the $(if $(filter validate,$(EVAL_SPLIT)),held-out,$(EVAL_SPLIT)) objects"

# The engines' agreement (issue #27, docs/simulation.md): the committed benchmark set simulated by Simbody (the
# evaluator) and MuJoCo (the cross-check), with a report of both verdicts. `make agreement-set` rebuilds the set:
# approach seeds (every shape x AGREE_HANDS), a sample of AGREE_TRAIN training grasps per seen hand, and
# AGREE_GEN generated grasps per hand x held-out object from the committed checkpoint.
AGREE_SET   ?= datasets/benchmarks/engines
AGREE_DIR   ?= out/agreement
AGREE_FILES := seeds training generated
AGREE_HANDS ?= parametric allegro shadowhand barrett
AGREE_SHAPES ?= box sphere cylinder ycb+lemon ycb+mustard_bottle ycb+baseball contactdb+camera ycb+pear contactdb+alarm_clock
AGREE_TRAIN ?= 30
AGREE_GEN   ?= 4
agreement: build objects
	@mkdir -p $(AGREE_DIR)
	$(foreach f,$(AGREE_FILES),$(RUN) eval --grasps $(AGREE_SET)/$(f).csv --engines simbody,mujoco --out $(AGREE_DIR)/$(f).eval.json && ) true
	$(RUN) report --results $(AGREE_FILES:%=$(AGREE_DIR)/%.eval.json) --out $(AGREE_DIR)/report --title "Simbody and MuJoCo on the agreement set"
agreement-set: build objects
	@mkdir -p $(AGREE_SET) $(AGREE_DIR)/seeds
	$(foreach h,$(AGREE_HANDS),$(foreach s,$(AGREE_SHAPES),$(RUN) eval --demo --hand $(h) --shape $(s) --save $(AGREE_DIR)/seeds/$(h).$(s).csv >/dev/null && )) true
	$(RUN) grasps --merge $(call comma_list,$(wildcard $(AGREE_DIR)/seeds/*.csv)) --out $(AGREE_SET)/seeds.csv
	$(RUN) grasps --merge $(GRASP_SET) --out $(AGREE_DIR)/training_all.csv
	awk -F, -v n=$(AGREE_TRAIN) 'NR == 1 { print; next } { rows[$$1] = rows[$$1] $$0 "\n"; count[$$1]++ } \
	  END { for (h in rows) { split(rows[h], r, "\n"); step = int(count[h] / n); for (i = 0; i < n; i++) print r[1 + i * step] } }' \
	  $(AGREE_DIR)/training_all.csv > $(AGREE_SET)/training.csv
	$(RUN) --jobs 1 generate --hands all --split validate --n $(AGREE_GEN) --out $(AGREE_SET)/generated.csv

# make report RESULTS="a.eval.json b.eval.json" [REPORT=out/report]
RESULTS ?=
REPORT  ?= out/report
report: build
	@test -n "$(RESULTS)" || { echo "usage: make report RESULTS=\"a.eval.json ...\" (from make eval)"; exit 2; }
	$(RUN) report --results $(RESULTS) --out $(REPORT)

# The paper's experiments (issue #31, docs/experiments.md), written to PAPER_DIR/report.md + .html beside the paper's
# own figures (datasets/benchmarks/paper_reference.yaml): Table I (PAPER_CKPT on the held-out objects, the paper's
# method and ours), Table II (`cpu` models trained from scratch on PAPER_GRASPS for PAPER_EPOCHS epochs with the full
# representation and without FPA, CFA, both), finger-length scaling (PAPER_CKPT with --finger-scale S on PAPER_HANDS)
# and the per-grasp time (`bench generate`; PAPER_BENCH=0 skips it). Every step is a file under PAPER_DIR, so an
# interrupted run resumes (training from its last.ckpt) and a finished step is not redone; PAPER_DIR/commands.txt
# lists the commands as they ran. `make paper-report` runs the steps without building first (the CLI test).
PAPER_DIR      ?= out/paper
PAPER_N        ?= 100
PAPER_EPOCHS   ?= 3
PAPER_CONFIG   ?= configs/cpu_long.json
PAPER_CKPT     ?= $(MODEL_CKPT)
PAPER_GRASPS   ?= $(PAPER_DIR)/grasps.fgs
PAPER_HANDS    ?= all
PAPER_OBJECTS  ?=
PAPER_SCALES   ?= 0.8 0.9 1.0 1.1 1.2
PAPER_ENGINES  ?= simbody
PAPER_BENCH    ?= 1
PAPER_VARIANTS := full nofpa nocfa none
PAPER_OURS     := $(funco_best_FLAGS)
full_TRAIN     :=
nofpa_TRAIN    := --no-fpa
nocfa_TRAIN    := --no-cfa
none_TRAIN     := --no-fpa --no-cfa
PAPER_GEN = $(RUN) generate --hands $(PAPER_HANDS) $(if $(PAPER_OBJECTS),--objects $(PAPER_OBJECTS),--split validate) \
            --n $(PAPER_N) --method funco-cpu
# $(call paper_step,COMMAND): logged to commands.txt, then run.
paper_step = mkdir -p $(@D) && echo '$(strip $(1))' >> $(PAPER_DIR)/commands.txt && $(1)
PAPER_FILES := $(PAPER_DIR)/table1/paper.eval.json $(PAPER_DIR)/table1/ours.eval.json \
               $(foreach v,$(PAPER_VARIANTS),$(PAPER_DIR)/ablation/$(v).eval.json) \
               $(foreach s,$(PAPER_SCALES),$(PAPER_DIR)/scaling/s$(s).eval.json) \
               $(if $(filter 1,$(PAPER_BENCH)),$(PAPER_DIR)/time.json,)
# Kept (not intermediate files that make deletes): the grasp files and the trained models.
.SECONDARY: $(foreach v,$(PAPER_VARIANTS),$(PAPER_DIR)/ablation/$(v).csv $(PAPER_DIR)/train/$(v)/model.ckpt) \
            $(foreach s,$(PAPER_SCALES),$(PAPER_DIR)/scaling/s$(s).csv)
paper: build objects
	$(MAKE) paper-report
paper-report: $(PAPER_FILES)
	$(FUNCO) paper --dir $(PAPER_DIR)
$(PAPER_DIR)/%.eval.json: $(PAPER_DIR)/%.csv
	$(call paper_step,$(RUN) eval --grasps $< --engines $(PAPER_ENGINES) --out $@)
$(PAPER_DIR)/table1/paper.csv:
	$(call paper_step,$(PAPER_GEN) --ckpt $(PAPER_CKPT) --out $@)
$(PAPER_DIR)/table1/ours.csv:
	$(call paper_step,$(PAPER_GEN) --ckpt $(PAPER_CKPT) $(PAPER_OURS) --out $@)
$(PAPER_DIR)/ablation/%.csv: $(PAPER_DIR)/train/%/model.ckpt
	$(call paper_step,$(PAPER_GEN) --ckpt $< $(PAPER_OURS) --out $@)
$(PAPER_DIR)/train/%/model.ckpt: $(PAPER_GRASPS)
	$(call paper_step,$(RUN) --jobs 1 train --config $(PAPER_CONFIG) --grasps $< --out $(@D) --epochs $(PAPER_EPOCHS) $($*_TRAIN))
	$(call paper_step,$(FUNCO) train --out $(@D) --export $@)
$(PAPER_DIR)/scaling/s%.csv:
	$(call paper_step,$(PAPER_GEN) --ckpt $(PAPER_CKPT) $(PAPER_OURS) --finger-scale $* --out $@)
$(PAPER_DIR)/grasps.fgs:
	$(call paper_step,$(RUN) grasps --merge $(TRAIN_GRASPS)$(comma)$(HELDOUT_SET) --out $@)
$(PAPER_DIR)/time.json:
	$(call paper_step,$(RUN) --jobs 1 --json bench generate > $@.tmp && mv $@.tmp $@)

BENCHES ?= hands objects autograd data eval
bench: build
	@for b in $(BENCHES); do echo "== bench $$b"; $(RUN) bench $$b || exit 1; done

clean:
	rm -rf $(BUILD)
