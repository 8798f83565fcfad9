/* The six potentiometers A0..A5, converted one after the other in the background. */
#ifndef ADC_H
#define ADC_H

#include <stdbool.h>
#include <stdint.h>

#define ADC_CHANNELS 6

void adc_init(void);

/* The latest 10-bit count of each channel (at most one sweep, ~0.7 ms, old). */
void adc_latest(uint16_t counts[ADC_CHANNELS]);

/* True once after each conversion (every ~104 us): the main loop's slow clock. */
bool adc_take_conversion(void);

#endif
