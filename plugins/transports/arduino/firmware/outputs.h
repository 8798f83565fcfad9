/* Six L293D channels: PWM on the enable input, direction on the input pair
 * (pins and timers of docs/protocol.md). */
#ifndef OUTPUTS_H
#define OUTPUTS_H

#include <stdint.h>

#define OUTPUTS 6
#define DUTY_FULL 1000

/* Starts the three timers (8-bit fast PWM, clk/64 = 977 Hz) with every output low. */
void outputs_init(void);

/* duty in 1/1000 of full scale, clamped to -1000..1000; the sign is the direction. */
void outputs_set(uint8_t joint, int16_t duty);

void outputs_zero(void);

#endif
