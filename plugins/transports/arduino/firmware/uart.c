#include <avr/interrupt.h>
#include <avr/io.h>

#include "uart.h"

/* U2X halves the divider, so UBRR = F_CPU / (8 BAUD) - 1, rounded: 1 at 1 Mbaud (exact),
 * 16 at 115200 (117 647 baud, +2.1 %, as the Arduino core does). */
#define UBRR_VALUE ((F_CPU + 4UL * BAUD) / (8UL * BAUD) - 1)
#define BAUD_REAL (F_CPU / (8UL * (UBRR_VALUE + 1)))
#if BAUD_REAL * 1000 > BAUD * 1025 || BAUD_REAL * 1000 < BAUD * 975
#error "BAUD is more than 2.5 % off at this F_CPU"
#endif

/* Sizes are powers of two so the indices wrap with a mask. Receive: more than three
 * COMMAND frames; transmit: two STATE frames. */
#define RX_SIZE 64
#define TX_SIZE 64

static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;
static volatile bool rx_lost;
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;

void uart_init(void)
{
    /* U2X before the divider: the order does not matter to the chip, but simavr derives
     * its byte time from U2X only when UBRR0L is written. */
    UCSR0A = _BV(U2X0);
    UBRR0 = UBRR_VALUE;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

ISR(USART_RX_vect)
{
    bool overrun = UCSR0A & _BV(DOR0);   /* must be read before UDR0 */
    uint8_t byte = UDR0;
    uint8_t next = (rx_head + 1) & (RX_SIZE - 1);
    if (overrun || next == rx_tail)
        rx_lost = true;
    if (next != rx_tail) {
        rx_buf[rx_head] = byte;
        rx_head = next;
    }
}

bool uart_read(uint8_t *byte)
{
    uint8_t tail = rx_tail;
    if (tail == rx_head)
        return false;
    *byte = rx_buf[tail];
    rx_tail = (tail + 1) & (RX_SIZE - 1);
    return true;
}

bool uart_pending(void)
{
    return rx_tail != rx_head;
}

bool uart_take_lost(void)
{
    cli();
    bool lost = rx_lost;
    rx_lost = false;
    sei();
    return lost;
}

ISR(USART_UDRE_vect)
{
    uint8_t tail = tx_tail;
    if (tail == tx_head) {
        UCSR0B &= ~_BV(UDRIE0);   /* nothing left: stop the interrupt until the next write */
        return;
    }
    UDR0 = tx_buf[tail];
    tx_tail = (tail + 1) & (TX_SIZE - 1);
}

void uart_write(const uint8_t *data, uint8_t len)
{
    uint8_t head = tx_head;   /* only this function moves tx_head */
    while (len--) {
        uint8_t next = (head + 1) & (TX_SIZE - 1);
        while (next == tx_tail)
            ;   /* full: the UDRE interrupt frees a byte every 10 bit times */
        tx_buf[head] = *data++;
        tx_head = head = next;
        /* The interrupt stops itself when it finds the ring empty; once a byte is published
         * while it is on, it will send that byte, so it is only switched on when off. */
        if (!(UCSR0B & _BV(UDRIE0))) {
            cli();
            UCSR0B |= _BV(UDRIE0);
            sei();
        }
    }
}
