/* Framing of docs/protocol.md: COBS (Cheshire & Baker 1999) and CRC-16/XMODEM. */
#ifndef FRAME_H
#define FRAME_H

#include <stdint.h>

#define FRAME_MAX_BODY 32                   /* seq, type, payload, crc */
#define FRAME_MAX_WIRE (FRAME_MAX_BODY + 2) /* COBS-encoded, without the 0x00 delimiter */

/* CRC-16/XMODEM (poly 0x1021, init 0, MSB first) = Python's binascii.crc_hqx(data, 0). */
uint16_t frame_crc(const uint8_t *data, uint8_t len);

/* COBS-encodes len <= FRAME_MAX_BODY bytes into out (len + 1 bytes, no 0x00 among them);
 * returns the encoded length. */
uint8_t frame_cobs_encode(const uint8_t *in, uint8_t len, uint8_t *out);

/* Decodes len COBS bytes (no delimiter) into out (at most len bytes);
 * returns the decoded length, or -1 if the bytes are not valid COBS. */
int8_t frame_cobs_decode(const uint8_t *in, uint8_t len, uint8_t *out);

#endif
