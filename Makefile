# Front door of the toolkit: every stage and check is one target here.
BUILD ?= build
JOBS  ?= $(shell nproc)
FUNCO := $(BUILD)/funco
DATA  ?=
CACHE ?= cache
RUN   := $(FUNCO) --cache $(CACHE) $(if $(DATA),--data $(DATA),)

.PHONY: all deps configure build test demo hands objects bench clean

all: build

deps:
	bash .ci/deps.sh

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

configure: $(BUILD)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS) --timeout 900

demo: build
	$(RUN) demo --out out/demo

hands: build
	$(RUN) hands --all

objects: build
	$(RUN) objects --all

bench: build
	$(RUN) bench hands

clean:
	rm -rf $(BUILD)
