/* Framing of docs/protocol.md: COBS (Cheshire & Baker 1999) and CRC-16/XMODEM. */
#ifndef FRAME_H
#define FRAME_H

#include <stdbool.h>
#include <stdint.h>

#define FRAME_MAX_BODY 32                   /* seq, type, payload, crc */
#define FRAME_MAX_WIRE (FRAME_MAX_BODY + 2) /* COBS-encoded, without the 0x00 delimiter */

/* Appends the CRC-16/XMODEM of body[0..len) (poly 0x1021, init 0, MSB first = Python's
 * binascii.crc_hqx(data, 0)) to body, big-endian, and COBS-encodes the len + 2 bytes into
 * wire, followed by the 0x00 delimiter; returns the bytes written (len + 4 at most).
 * body must have room for len + 2 bytes, len + 2 <= FRAME_MAX_BODY. */
uint8_t frame_encode(uint8_t *body, uint8_t len, uint8_t *wire);

/* A frame received a byte at a time: each byte is COBS-decoded and taken into the CRC as
 * it arrives (within the 160 cycles of a byte time at 1 Mbaud), so that at the 0x00
 * delimiter the frame is only checked, not decoded. */
struct frame_rx {
    uint8_t body[FRAME_MAX_WIRE];   /* FRAME_MAX_WIRE encoded bytes decode to fewer */
    uint8_t len;        /* bytes decoded into body */
    uint8_t wire;       /* encoded bytes received */
    uint8_t left;       /* data bytes still due in the current COBS block */
    uint8_t code;       /* that block's code byte; 0 before the first */
    uint16_t crc;       /* CRC-16/XMODEM of body[0..len) */
    bool dropped;       /* longer than any valid frame, or bytes lost: skipped to the delimiter */
};

void frame_rx_reset(struct frame_rx *rx);

/* One byte of the frame (never 0x00); true when it makes the frame longer than any valid
 * one (the frame is then dropped). */
bool frame_rx_byte(struct frame_rx *rx, uint8_t byte);

/* At the delimiter: the body's length if the bytes were valid COBS and the CRC over the
 * whole body, its own last two bytes included, is zero (CRC-16/XMODEM leaves no remainder
 * over a message followed by its CRC); -1 otherwise. */
int8_t frame_rx_end(const struct frame_rx *rx);

#endif
