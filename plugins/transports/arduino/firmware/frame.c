#include <util/crc16.h>

#include "frame.h"

uint16_t frame_crc(const uint8_t *data, uint8_t len)
{
    uint16_t crc = 0;
    while (len--)
        crc = _crc_xmodem_update(crc, *data++);
    return crc;
}

uint8_t frame_cobs_encode(const uint8_t *in, uint8_t len, uint8_t *out)
{
    /* Every 0x00 becomes the distance to the next one; bodies are short (< 254 bytes),
     * so there is never a full 255-code block. */
    uint8_t code_at = 0, n = 1, code = 1;
    for (uint8_t i = 0; i < len; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = n++;
            code = 1;
        } else {
            out[n++] = in[i];
            code++;
        }
    }
    out[code_at] = code;
    return n;
}

int8_t frame_cobs_decode(const uint8_t *in, uint8_t len, uint8_t *out)
{
    uint8_t i = 0, n = 0;
    while (i < len) {
        uint8_t code = in[i];
        if (code == 0 || code > len - i)
            return -1;
        for (uint8_t k = 1; k < code; k++)
            out[n++] = in[i + k];
        i += code;
        if (code != 0xFF && i < len)
            out[n++] = 0;
    }
    return (int8_t)n;
}
