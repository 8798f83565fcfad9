/* USART0, 8N1 at BAUD with U2X, interrupt-driven in both directions through ring buffers. */
#ifndef UART_H
#define UART_H

#include <stdbool.h>
#include <stdint.h>

void uart_init(void);

/* Next received byte into *byte; false when none is waiting. */
bool uart_read(uint8_t *byte);

/* True if received bytes are waiting. */
bool uart_pending(void);

/* True (once) if received bytes were lost since the last call: the receive ring was full
 * or the USART overran. */
bool uart_take_lost(void);

/* Queues bytes for sending. Waits only while the transmit ring is full, which is bounded
 * by the time one frame takes on the wire. */
void uart_write(const uint8_t *data, uint8_t len);

#endif
