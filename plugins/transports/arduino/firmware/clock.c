#include <avr/interrupt.h>
#include <avr/io.h>

#include "clock.h"

/* At 16 MHz / 64 one Timer0 count is 4 us and one 8-bit overflow 1024 us. */
static volatile uint32_t overflows;

void clock_init(void)
{
    TIMSK0 |= _BV(TOIE0);
}

ISR(TIMER0_OVF_vect)
{
    overflows++;
}

uint32_t clock_us(void)
{
    uint8_t sreg = SREG;
    cli();
    uint32_t n = overflows;
    uint8_t count = TCNT0;
    /* An overflow that happened after cli() is pending but not yet counted; a count of 255
     * was read before it. */
    if ((TIFR0 & _BV(TOV0)) && count < 255)
        n++;
    SREG = sreg;
    return n * 1024UL + count * 4UL;
}
