#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdbool.h>

#include "outputs.h"

struct channel {
    volatile uint8_t *ocr;      /* compare register of the PWM pin */
    volatile uint8_t *tccra;    /* its timer's control register A */
    uint8_t com;                /* COMnx1 in it: non-inverting PWM on the pin */
    volatile uint8_t *port;     /* port of the PWM pin */
    uint8_t pwm;                /* its bit */
    volatile uint8_t *dir_port; /* port of the direction pin */
    uint8_t dir;                /* its bit */
};

static const struct channel channels[OUTPUTS] = {
    {&OCR2B, &TCCR2A, _BV(COM2B1), &PORTD, _BV(PD3), &PORTD, _BV(PD2)},  /* hip L:   3, 2 */
    {&OCR0B, &TCCR0A, _BV(COM0B1), &PORTD, _BV(PD5), &PORTD, _BV(PD4)},  /* knee L:  5, 4 */
    {&OCR0A, &TCCR0A, _BV(COM0A1), &PORTD, _BV(PD6), &PORTD, _BV(PD7)},  /* ankle L: 6, 7 */
    {&OCR1AL, &TCCR1A, _BV(COM1A1), &PORTB, _BV(PB1), &PORTB, _BV(PB0)}, /* hip R:   9, 8 */
    {&OCR1BL, &TCCR1A, _BV(COM1B1), &PORTB, _BV(PB2), &PORTB, _BV(PB4)}, /* knee R: 10, 12 */
    {&OCR2A, &TCCR2A, _BV(COM2A1), &PORTB, _BV(PB3), &PORTB, _BV(PB5)},  /* ankle R: 11, 13 */
};

void outputs_init(void)
{
    /* Compare outputs disconnected (COM bits 0): the pins follow their PORT bits, low. */
    PORTD &= ~(_BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD5) | _BV(PD6) | _BV(PD7));
    PORTB &= ~(_BV(PB0) | _BV(PB1) | _BV(PB2) | _BV(PB3) | _BV(PB4) | _BV(PB5));
    DDRD |= _BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD5) | _BV(PD6) | _BV(PD7);
    DDRB |= _BV(PB0) | _BV(PB1) | _BV(PB2) | _BV(PB3) | _BV(PB4) | _BV(PB5);

    TCCR0A = _BV(WGM01) | _BV(WGM00);               /* mode 3: fast PWM, TOP 0xFF */
    TCCR0B = _BV(CS01) | _BV(CS00);                 /* clk/64 */
    /* Timer1 is 16-bit; mode 5 makes it an 8-bit fast PWM like the others. Only the low
     * bytes of OCR1A/B are written afterwards, which copies the TEMP byte (0, nothing else
     * writes a Timer1 high byte) into the high bytes. */
    OCR1A = 0;
    OCR1B = 0;
    TCCR1A = _BV(WGM10);
    TCCR1B = _BV(WGM12) | _BV(CS11) | _BV(CS10);    /* mode 5, clk/64 */
    TCCR2A = _BV(WGM21) | _BV(WGM20);               /* mode 3: fast PWM, TOP 0xFF */
    TCCR2B = _BV(CS22);                             /* clk/64 (Timer2's own prescaler code) */
}

/* One channel: OCR (0..255) on the PWM pin, direction pin high if reverse. */
static void write_channel(const struct channel *c, uint8_t ocr, bool reverse)
{
    if (reverse)
        *c->dir_port |= c->dir;
    else
        *c->dir_port &= ~c->dir;

    if (ocr == 0 || ocr == 255) {
        /* The extremes are plain port levels with the compare output disconnected: in fast
         * PWM, OCR = 0 still gives a one-count spike every period (a 4-us pulse into the
         * bridge), and full scale is a steady high without relying on the OCR = TOP case. */
        *c->tccra &= ~c->com;
        if (ocr)
            *c->port |= c->pwm;
        else
            *c->port &= ~c->pwm;
    } else {
        *c->ocr = ocr;            /* double-buffered: takes effect at the next BOTTOM */
        *c->port &= ~c->pwm;      /* the level the pin returns to when disconnected */
        *c->tccra |= c->com;
    }
}

/* All six, interrupts held off (a few us: less than a byte time at 1 Mbaud, which the
 * USART's receive buffer covers). */
static void write_all(const uint8_t ocr[OUTPUTS], uint8_t reverse)
{
    uint8_t sreg = SREG;
    cli();
    for (uint8_t j = 0; j < OUTPUTS; j++)
        write_channel(&channels[j], ocr[j], reverse & (1 << j));
    SREG = sreg;
}

void outputs_set(const int16_t duty[OUTPUTS])
{
    uint8_t ocr[OUTPUTS], reverse = 0;
    for (uint8_t j = 0; j < OUTPUTS; j++) {
        int16_t d = duty[j];
        if (d > DUTY_FULL)
            d = DUTY_FULL;
        if (d < -DUTY_FULL)
            d = -DUTY_FULL;
        /* OCR = |d| * 255 / 1000, as (|d| * 16712) >> 16: equal for every |d| <= 1000, and a
         * multiplication instead of a division (~200 cycles a joint) */
        ocr[j] = (uint8_t)(((uint32_t)(uint16_t)(d < 0 ? -d : d) * 16712U) >> 16);
        if (d < 0)
            reverse |= 1 << j;
    }
    write_all(ocr, reverse);
}

void outputs_zero(void)
{
    static const uint8_t zero[OUTPUTS];
    write_all(zero, 0);
}
