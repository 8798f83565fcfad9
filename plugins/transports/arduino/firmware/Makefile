# The Brat board firmware for an Arduino UNO (ATmega328P at 16 MHz), bare avr-libc.
#
#   make                  build/brat_board.elf and .hex at 1 000 000 baud
#   make BAUD=115200      build/brat_board_115200.elf and .hex (any BAUD given names the files)
#   make flash PORT=/dev/ttyACM0 [BAUD=...]   upload with avrdude through the UNO's bootloader
#   make BUILD=DIR        put the outputs in DIR instead of build/
#
# Debian/Ubuntu packages: gcc-avr avr-libc binutils-avr (and avrdude to flash).

MCU    ?= atmega328p
F_CPU  ?= 16000000UL
BUILD  ?= build
PORT   ?= /dev/ttyACM0

ifeq ($(origin BAUD),undefined)
BAUD := 1000000
NAME := brat_board
else
NAME := brat_board_$(BAUD)
endif

CC      = avr-gcc
OBJCOPY = avr-objcopy
SIZE    = avr-size
CFLAGS  = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DBAUD=$(BAUD)UL -Os -flto -std=gnu11 -Wall -Wextra -Werror \
          -ffunction-sections -fdata-sections -Wl,--gc-sections

SRC = main.c uart.c outputs.c adc.c clock.c frame.c
HDR = uart.h outputs.h adc.h clock.h frame.h

ELF = $(BUILD)/$(NAME).elf
HEX = $(BUILD)/$(NAME).hex

all: $(ELF) $(HEX)

$(ELF): $(SRC) $(HDR) Makefile
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -o $@ $(SRC)
	$(SIZE) $@

$(HEX): $(ELF)
	$(OBJCOPY) -O ihex -R .eeprom $< $@

flash: $(HEX)
	avrdude -p $(MCU) -c arduino -P $(PORT) -b 115200 -U flash:w:$(HEX):i

clean:
	rm -rf $(BUILD)

.PHONY: all flash clean
