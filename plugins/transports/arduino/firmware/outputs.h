/* Six L293D channels: PWM on the enable input, direction on the input pair
 * (pins and timers of docs/protocol.md). */
#ifndef OUTPUTS_H
#define OUTPUTS_H

#include <stdint.h>

#define OUTPUTS 6
#define DUTY_FULL 1000

/* Starts the three timers (8-bit fast PWM, clk/64 = 977 Hz) with every output low. */
void outputs_init(void);

/* Duties in 1/1000 of full scale, each clamped to -1000..1000; the sign is the direction.
 * The six levels are worked out first and then written back to back with interrupts held
 * off, so the six outputs change within a few microseconds of each other. */
void outputs_set(const int16_t duty[OUTPUTS]);

/* Every output zero (the same back-to-back write, without the arithmetic). */
void outputs_zero(void);

#endif
