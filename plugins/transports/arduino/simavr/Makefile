# The simavr harness that runs the Brat board firmware on an emulated ATmega328P.
#
#   make              build/brat_simavr
#   make BUILD=DIR    put it in DIR instead
#
# Debian/Ubuntu packages: simavr libsimavr-dev libelf-dev pkg-config (and gcc, make).

BUILD ?= build
CC    ?= cc

SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
SIMAVR_LIBS   := $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf

CFLAGS ?= -O2
CFLAGS += -std=gnu11 -Wall -Wextra -Wno-missing-field-initializers $(SIMAVR_CFLAGS)

$(BUILD)/brat_simavr: harness.c Makefile
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ harness.c $(SIMAVR_LIBS)

clean:
	rm -rf $(BUILD)

.PHONY: clean
