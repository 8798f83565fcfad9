/*
 * The Brat board: an Arduino UNO (ATmega328P, 16 MHz) between the host and six L293D
 * channels and six potentiometers, speaking the serial protocol of docs/protocol.md.
 *
 * The main loop assembles frames from the receive ring, answers HELLO with HELLO_ACK,
 * COMMAND and POLL with STATE (COMMAND_QUIET is applied and not answered), and trips the
 * 50-ms watchdog. Everything time-critical runs in
 * interrupts (USART receive/transmit, ADC sweep, Timer0 clock), so the loop never waits
 * longer than one outgoing frame and sleeps (idle mode) whenever there is nothing to do.
 */
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdbool.h>

#include "adc.h"
#include "clock.h"
#include "frame.h"
#include "outputs.h"
#include "uart.h"

#define VERSION 2
#define FW_MAJOR 1
#define FW_MINOR 2

enum { HELLO = 0x01, HELLO_ACK = 0x81, COMMAND = 0x02, STATE = 0x82, POLL = 0x04, COMMAND_QUIET = 0x05 };
enum { FLAG_WATCHDOG = 1, FLAG_CRC_ERROR = 2, FLAG_OVERFLOW = 4, FLAG_IDLE = 8 };

#define HELLO_LEN 1
#define POLL_LEN 0
#define COMMAND_LEN (2 * OUTPUTS)
#define WATCHDOG_US 50000UL

static uint8_t tx_seq;             /* seq of the next frame this board sends */
static uint8_t flags;              /* WATCHDOG, CRC_ERROR, OVERFLOW since the last STATE */
static uint16_t crc_errors;        /* rejected frames since reset */
static bool idle = true;           /* outputs zero: no COMMAND (of either kind) since reset or the watchdog */
static uint32_t last_command_us;

static struct frame_rx rx;        /* the frame being received */

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = v >> 8;
    p[1] = v;
}

static void put32(uint8_t *p, uint32_t v)
{
    put16(p, v >> 16);
    put16(p + 2, v);
}

/* Outgoing frames are assembled in place: the payload at tx_body + 2, then send(). */
static uint8_t tx_body[FRAME_MAX_BODY];

static void send(uint8_t type, uint8_t len)
{
    uint8_t wire[FRAME_MAX_WIRE + 1];
    tx_body[0] = tx_seq++;
    tx_body[1] = type;
    uart_write(wire, frame_encode(tx_body, len + 2, wire));
}

static void send_hello_ack(void)
{
    uint8_t *p = tx_body + 2;
    p[0] = VERSION;
    p[1] = FW_MAJOR;
    p[2] = FW_MINOR;
    p[3] = OUTPUTS;
    put32(p + 4, clock_us());
    send(HELLO_ACK, 8);
}

static void send_state(uint8_t ack)
{
    uint8_t *p = tx_body + 2;
    uint16_t counts[ADC_CHANNELS];
    adc_latest(counts);
    for (uint8_t i = 0; i < ADC_CHANNELS; i++)
        put16(p + 2 * i, counts[i]);
    put32(p + 12, clock_us());
    p[16] = flags | (idle ? FLAG_IDLE : 0);
    put16(p + 17, crc_errors);
    p[19] = ack;
    flags = 0;
    send(STATE, 20);
}

static void apply_command(const uint8_t *payload)
{
    int16_t duty[OUTPUTS];
    for (uint8_t j = 0; j < OUTPUTS; j++)
        duty[j] = (int16_t)((uint16_t)payload[2 * j] << 8 | payload[2 * j + 1]);
    outputs_set(duty);
    /* The watchdog counts from the COMMAND (either kind) taking effect: every output is then
     * zeroed no earlier than 50 ms after it got the COMMAND's duty. */
    last_command_us = clock_us();
    idle = false;
}

static void reject(void)
{
    crc_errors++;
    flags |= FLAG_CRC_ERROR;
}

/* One complete frame, decoded as it arrived: accepted only if it was valid COBS, its CRC
 * matches, its type is one the host sends and its payload has that type's length. */
static void handle_frame(void)
{
    int8_t n = frame_rx_end(&rx);
    if (n < 4) {
        reject();
        return;
    }
    const uint8_t *body = rx.body;
    uint8_t type = body[1], payload_len = n - 4;
    bool known = (type == HELLO && payload_len == HELLO_LEN) || (type == POLL && payload_len == POLL_LEN) ||
                 ((type == COMMAND || type == COMMAND_QUIET) && payload_len == COMMAND_LEN);
    if (!known) {
        reject();
        return;
    }
    if (type == HELLO) {
        send_hello_ack();
    } else if (type == POLL) {
        send_state(body[0]);
    } else {
        /* The answer first: its bytes leave while the outputs are written (~50 us), and it
         * reports what they are about to be (not IDLE). */
        if (type == COMMAND) {
            idle = false;
            send_state(body[0]);
        }
        apply_command(body + 2);
    }
}

/* Frame assembly: 0x00 ends a frame (an empty one is ignored); a frame longer than any
 * valid one is dropped up to the next delimiter, so memory stays bounded. */
static void receive(uint8_t byte)
{
    if (byte == 0) {
        if (rx.wire || rx.dropped)
            handle_frame();
        frame_rx_reset(&rx);
    } else if (frame_rx_byte(&rx, byte)) {
        flags |= FLAG_OVERFLOW;
    }
}

static void check_watchdog(void)
{
    if (!idle && clock_us() - last_command_us > WATCHDOG_US) {
        outputs_zero();
        idle = true;
        flags |= FLAG_WATCHDOG;
    }
}

int main(void)
{
    outputs_init();   /* first: every output low from reset on */
    clock_init();
    adc_init();
    uart_init();
    set_sleep_mode(SLEEP_MODE_IDLE);   /* timers, USART and ADC keep running */
    sei();

    for (;;) {
        uint8_t byte;
        while (uart_read(&byte))
            receive(byte);
        if (uart_take_lost()) {
            /* Bytes were lost, most likely from the frame being assembled: drop it. */
            flags |= FLAG_OVERFLOW;
            rx.dropped = true;
        }
        /* Once per ADC conversion (~104 us), not per byte: reading the clock costs a third
         * of a byte time at 1 Mbaud. */
        if (adc_take_conversion())
            check_watchdog();

        /* Sleep until the next interrupt (an ADC conversion ends every ~104 us, so the
         * watchdog is checked at least that often). SEI takes effect after the next
         * instruction, so a byte that arrives after the check still wakes the SLEEP. */
        cli();
        if (!uart_pending()) {
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
