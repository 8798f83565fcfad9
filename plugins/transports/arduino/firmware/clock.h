/* Board time in microseconds, from Timer0 (which also drives the PWM of pins 5 and 6). */
#ifndef CLOCK_H
#define CLOCK_H

#include <stdint.h>

/* Enables the Timer0 overflow interrupt; Timer0 must already run at clk/64 (outputs_init). */
void clock_init(void);

/* Microseconds since clock_init, 4-us resolution, wraps at 2^32. */
uint32_t clock_us(void);

#endif
