#include <avr/interrupt.h>
#include <avr/io.h>

#include "adc.h"

/* Each conversion takes 13 ADC clocks at 16 MHz / 128 = 125 kHz (104 us), a sweep of six
 * ~0.63 ms. The interrupt stores a result, selects the next channel and starts it: in the
 * ADC's own free-running mode the next conversion would already have started with the old
 * channel when the interrupt runs, so results would trail the channel selection. */
static volatile uint16_t counts[ADC_CHANNELS];
static volatile uint8_t channel;
static volatile bool converted;   /* a conversion ended since adc_take_conversion() */

void adc_init(void)
{
    DIDR0 = 0x3F;                 /* A0..A5 analog only: no digital input buffers */
    ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
    /* One sweep by polling first (~0.7 ms), so that even the first STATE reports readings. */
    for (uint8_t c = 0; c < ADC_CHANNELS; c++) {
        ADMUX = _BV(REFS0) | c;   /* AVCC (5 V) reference */
        ADCSRA |= _BV(ADSC);
        while (ADCSRA & _BV(ADSC))
            ;
        counts[c] = ADC;
    }
    /* Then the interrupt takes over from channel 0 (writing ADIF = 1 clears the flag the
     * polled conversions left set). */
    ADMUX = _BV(REFS0);
    ADCSRA |= _BV(ADIF) | _BV(ADIE) | _BV(ADSC);
}

ISR(ADC_vect)
{
    counts[channel] = ADC;
    channel = channel + 1 == ADC_CHANNELS ? 0 : channel + 1;
    ADMUX = _BV(REFS0) | channel;
    ADCSRA |= _BV(ADSC);
    converted = true;
}

bool adc_take_conversion(void)
{
    /* Not atomic: a conversion ending between these two lines is seen with the next one. */
    bool was = converted;
    converted = false;
    return was;
}

void adc_latest(uint16_t out[ADC_CHANNELS])
{
    uint8_t sreg = SREG;
    cli();   /* 16-bit values written by the interrupt */
    for (uint8_t i = 0; i < ADC_CHANNELS; i++)
        out[i] = counts[i];
    SREG = sreg;
}
