/*
 * brat_simavr: the Brat board firmware on an emulated ATmega328P at 16 MHz (simavr),
 * coupled to a plant simulated elsewhere.
 *
 *   brat_simavr FIRMWARE.elf
 *
 * USART0 is bridged to a pseudo-terminal the harness creates; its slave device is printed
 * as the first line on stdout ("pty /dev/pts/N"). The plant is coupled by a line protocol
 * on stdin/stdout, in lockstep:
 *
 *   step <us> <adc0> ... <adc5>    run the AVR for <us> microseconds of simulated time
 *                                  (16 cycles each) with A0..A5 reading these counts
 *   -> pwm <d0> ... <d5> <t_us> <frames>
 *                                  signed duty of each joint measured on the emulated pins
 *                                  over that step, in [-1, 1], the board time at its end and
 *                                  the number of frames (0x00 delimiters) the firmware has
 *                                  sent since reset
 *   gate 1                         -> gate 1: lockstep with a host (gate 0 undoes it): the
 *                                  pty's bytes reach the USART only through `frame`, and
 *                                  what the USART sends reaches the pty only on `flush`
 *   frame <ms>                     -> frame <hex>: wait up to <ms> milliseconds for the next
 *                                  whole frame from the pty (its bytes up to and with the
 *                                  0x00 delimiter), which the USART is then given from the
 *                                  next step on; -> none if none came, or stdin has a line
 *   flush                          -> flushed <n>: the bytes the USART sent, written to the pty
 *   stats                          -> stats <sim_us> <run_us>: simulated time so far and the
 *                                  host time spent running the AVR (for speed measurements)
 *   pace <chunk_us>                -> pace <chunk_us>: from now on every step follows the wall
 *                                  clock (CLOCK_MONOTONIC), in chunks of <chunk_us>: a chunk
 *                                  starts no earlier than its simulated time, the pty's bytes
 *                                  are moved before and after each chunk (so a byte waits at
 *                                  most a chunk), and a harness more than 0.1 s behind resumes
 *                                  from the present; "pace 0" returns to lockstep
 *   quit                           (or end of input) exit
 *
 * A duty is the fraction of the step during which the PWM pin was high, counted negative
 * while the joint's direction pin was high: the average voltage an L293D channel applies,
 * in units of its supply.
 */
#define _GNU_SOURCE   /* posix_openpt, ptsname, cfmakeraw */
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

#include "avr_adc.h"
#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_timer.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"

#define F_CPU 16000000UL
#define CYCLES_PER_US (F_CPU / 1000000UL)
#define VREF_MV 5000          /* AVCC = AREF = 5 V: the firmware's ADC reference is AVCC */
#define JOINTS 6

/* ATmega328P data-space addresses (datasheet, register summary). */
#define ADDR_PORTB 0x25
#define ADDR_PORTD 0x2B
#define ADDR_TCCR0A 0x44
#define ADDR_TCCR1A 0x80
#define ADDR_TCCR2A 0xB0

enum { PORT_B, PORT_D };

/* Pins and timers of docs/protocol.md. */
struct joint {
    uint8_t pwm_port, pwm_bit;   /* the PWM pin (an output compare pin) */
    char timer;                  /* '0', '1', '2' */
    uint8_t comp;                /* 0 = A, 1 = B */
    uint8_t dir_port, dir_bit;   /* the direction pin */

    /* measurement state */
    uint16_t tccra;              /* address of the timer's TCCRnA */
    uint8_t com_mask;            /* COMnx1:0 in it */
    int oc;                      /* the compare unit's output (simavr's TIMER_IRQ_OUT_COMP) */
    int pwm, dir;                /* pin levels now */
    avr_cycle_count_t since;     /* cycle of the last level change or step start */
    int64_t signed_high;         /* cycles high in this step, negative while dir is high */
};

static struct joint joints[JOINTS] = {
    {PORT_D, 3, '2', 1, PORT_D, 2},   /* hip L:   pin 3 (OC2B), dir 2 */
    {PORT_D, 5, '0', 1, PORT_D, 4},   /* knee L:  pin 5 (OC0B), dir 4 */
    {PORT_D, 6, '0', 0, PORT_D, 7},   /* ankle L: pin 6 (OC0A), dir 7 */
    {PORT_B, 1, '1', 0, PORT_B, 0},   /* hip R:   pin 9 (OC1A), dir 8 */
    {PORT_B, 2, '1', 1, PORT_B, 4},   /* knee R:  pin 10 (OC1B), dir 12 */
    {PORT_B, 3, '2', 0, PORT_B, 5},   /* ankle R: pin 11 (OC2A), dir 13 */
};

static avr_t *avr;
static FILE *proto;                    /* the line protocol's output (the original stdout) */
static uint8_t port_value[2];          /* PORTB, PORTD as last written by the firmware */
static uint8_t tccra_seen[3];

static int pty_master;
static avr_irq_t *uart_input;
static int uart_ready;                 /* simavr's XON/XOFF: room in the USART's receive FIFO */
static uint8_t rx_buf[4096];           /* bytes from the pty not yet given to the USART */
static size_t rx_len, rx_pos;
static int gated;                      /* lockstep: rx only through `frame`, tx only on `flush` */
static size_t rx_gate;                 /* gated: the USART may be given rx_buf[rx_pos .. rx_gate) */
static unsigned long frames_out;       /* 0x00 bytes the USART has sent */
static uint8_t tx_buf[4096];           /* bytes from the USART not yet written to the pty */
static size_t tx_len;
static unsigned long tx_dropped;
static double run_seconds;             /* host time spent running the AVR */
static avr_cycle_count_t pace_cycles;  /* real-time chunk, cycles; 0 = lockstep */
static double pace_anchor = -1.0;      /* host time at simulated time 0, when pacing */
#define PACE_BEHIND_RESET_S 0.1

static void die(const char *what, int err)
{
    fprintf(stderr, "brat_simavr: %s%s%s\n", what, err ? ": " : "", err ? strerror(err) : "");
    exit(1);
}

/* --- pin measurement ------------------------------------------------------------------ */

static uint16_t tccra_addr(char timer)
{
    return timer == '0' ? ADDR_TCCR0A : timer == '1' ? ADDR_TCCR1A : ADDR_TCCR2A;
}

/* Close the current level interval of a joint at cycle `now`. */
static void account(struct joint *j, avr_cycle_count_t now)
{
    if (j->pwm)
        j->signed_high += (j->dir ? -1 : 1) * (int64_t)(now - j->since);
    j->since = now;
}

/*
 * The pin levels of a joint as the AVR's output stage drives them: while its COMnx bits
 * connect the compare unit, the PWM pin is the compare unit's output; otherwise it is the
 * PORT bit. simavr's ioport re-drives every output pin of a port from PORT on any write to
 * that port, which would pull a timer-driven pin low until its next compare event (the
 * real output multiplexer does not), so the two sources are followed separately here.
 */
static void settle(struct joint *j)
{
    int connected = (avr->data[j->tccra] & j->com_mask) != 0;
    int pwm = connected ? j->oc : (port_value[j->pwm_port] >> j->pwm_bit) & 1;
    int dir = (port_value[j->dir_port] >> j->dir_bit) & 1;
    if (pwm != j->pwm || dir != j->dir) {
        account(j, avr->cycle);
        j->pwm = pwm;
        j->dir = dir;
    }
}

static void compare_output_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    struct joint *j = param;
    j->oc = value & 1;
    settle(j);
}

static void port_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    int port = (int)(intptr_t)param;
    port_value[port] = value;
    for (int i = 0; i < JOINTS; i++)
        if (joints[i].pwm_port == port || joints[i].dir_port == port)
            settle(&joints[i]);
}

/* COM bits change by register writes, which raise no IRQ: look after every instruction. */
static void check_compare_modes(void)
{
    static const uint16_t addr[3] = {ADDR_TCCR0A, ADDR_TCCR1A, ADDR_TCCR2A};
    for (int t = 0; t < 3; t++) {
        uint8_t v = avr->data[addr[t]];
        if (v != tccra_seen[t]) {
            tccra_seen[t] = v;
            for (int i = 0; i < JOINTS; i++)
                if (joints[i].tccra == addr[t])
                    settle(&joints[i]);
        }
    }
}

static void connect_pins(void)
{
    for (int i = 0; i < JOINTS; i++) {
        struct joint *j = &joints[i];
        j->tccra = tccra_addr(j->timer);
        j->com_mask = j->comp == 0 ? 0xC0 : 0x30;
        avr_irq_t *oc = avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ(j->timer), TIMER_IRQ_OUT_COMP + j->comp);
        if (!oc)
            die("no timer compare IRQ", 0);
        avr_irq_register_notify(oc, compare_output_hook, j);
    }
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), IOPORT_IRQ_REG_PORT),
                            port_hook, (void *)(intptr_t)PORT_B);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), IOPORT_IRQ_REG_PORT),
                            port_hook, (void *)(intptr_t)PORT_D);
}

/* --- USART0 <-> pty --------------------------------------------------------------------- */

static void uart_output_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq, (void)param;
    if ((value & 0xFF) == 0)
        frames_out++;
    if (tx_len < sizeof tx_buf)
        tx_buf[tx_len++] = value;
    else
        tx_dropped++;
}

static void uart_xon_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq, (void)value, (void)param;
    uart_ready = 1;
}

static void uart_xoff_hook(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq, (void)param;
    if (value)
        uart_ready = 0;
}

/* Give the USART what it has room for; it delivers the bytes to the firmware at the baud
 * rate, and says XOFF when its FIFO is full, so nothing is dropped at any baud. */
static void feed_uart(void)
{
    size_t limit = gated ? rx_gate : rx_len;
    while (uart_ready && rx_pos < limit)
        avr_raise_irq(uart_input, rx_buf[rx_pos++]);
}

static void read_pty(void)
{
    if (rx_pos == rx_len) {
        rx_pos = rx_len = 0;
        rx_gate = 0;
    } else if (rx_pos > 0 && rx_len == sizeof rx_buf) {   /* make room: drop what was given */
        memmove(rx_buf, rx_buf + rx_pos, rx_len - rx_pos);
        rx_len -= rx_pos;
        rx_gate -= rx_pos;
        rx_pos = 0;
    }
    if (rx_len == sizeof rx_buf)
        return;   /* the rest waits in the pty */
    ssize_t n = read(pty_master, rx_buf + rx_len, sizeof rx_buf - rx_len);
    if (n > 0)
        rx_len += n;
}

/* Gated: the end of the next whole frame after rx_gate in rx_buf (0 if there is none yet). */
static size_t next_frame_end(void)
{
    for (size_t i = rx_gate; i < rx_len; i++)
        if (rx_buf[i] == 0)
            return i + 1;
    return 0;
}

/* `frame <ms>`: wait for a whole frame from the pty, or a line on stdin, or the timeout. */
static void await_frame(unsigned long ms)
{
    double until = 0;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    until = ts.tv_sec + ts.tv_nsec * 1e-9 + ms * 1e-3;
    size_t end;
    while (!(end = next_frame_end())) {
        if (rx_len == sizeof rx_buf && rx_gate == 0 && rx_pos == 0) {
            end = rx_len;      /* a run longer than the buffer: hand it over as it is */
            break;
        }
        clock_gettime(CLOCK_MONOTONIC, &ts);
        double left = until - (ts.tv_sec + ts.tv_nsec * 1e-9);
        if (left <= 0) {
            fprintf(proto, "none\n");
            fflush(proto);
            return;
        }
        fd_set fds;
        FD_ZERO(&fds);
        FD_SET(pty_master, &fds);
        FD_SET(STDIN_FILENO, &fds);
        struct timeval tv = {(time_t)left, (suseconds_t)((left - (time_t)left) * 1e6)};
        int ready = select(pty_master > STDIN_FILENO ? pty_master + 1 : STDIN_FILENO + 1, &fds, NULL, NULL, &tv);
        if (ready > 0 && FD_ISSET(STDIN_FILENO, &fds) && !FD_ISSET(pty_master, &fds)) {
            fprintf(proto, "none\n");      /* the caller has something to say (quit) */
            fflush(proto);
            return;
        }
        if (ready > 0 && FD_ISSET(pty_master, &fds))
            read_pty();
    }
    fprintf(proto, "frame ");
    for (size_t i = rx_gate; i < end; i++)
        fprintf(proto, "%02x", rx_buf[i]);
    fprintf(proto, "\n");
    fflush(proto);
    rx_gate = end;
}

static size_t write_pty(void)
{
    size_t done = 0;
    while (done < tx_len) {
        ssize_t n = write(pty_master, tx_buf + done, tx_len - done);
        if (n <= 0) {
            /* Nobody reads the device and its buffer is full: a real link would drop too. */
            tx_dropped += tx_len - done;
            break;
        }
        done += n;
    }
    tx_len = 0;
    return done;
}

static const char *open_pty(void)
{
    pty_master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (pty_master < 0 || grantpt(pty_master) || unlockpt(pty_master))
        die("cannot create a pty", errno);
    const char *name = ptsname(pty_master);
    /* Keep the slave open ourselves: the device then stays usable while the host closes
     * and reopens it, and it starts raw (no echo, no line editing). */
    int slave = open(name, O_RDWR | O_NOCTTY);
    struct termios t;
    if (slave < 0 || tcgetattr(slave, &t))
        die("cannot open the pty slave", errno);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    return name;
}

/*
 * simavr 1.6 counts a parity bit in every USART frame, parity enabled or not, so an 8N1 byte
 * took 11 bit times instead of the chip's 10. After each chunk the byte time is set again
 * from the registers as the datasheet frames them: start, data bits, parity if UPM0 is
 * enabled, stop bits.
 */
#define ADDR_UCSR0A 0xC0
#define ADDR_UCSR0B 0xC1
#define ADDR_UCSR0C 0xC2
#define ADDR_UBRR0L 0xC4
#define ADDR_UBRR0H 0xC5
static avr_uart_t *uart0;

static void frame_uart_bytes(void)
{
    static const int data_bits[8] = {5, 6, 7, 8, 8, 8, 8, 9};
    uint8_t a = avr->data[ADDR_UCSR0A], b = avr->data[ADDR_UCSR0B], c = avr->data[ADDR_UCSR0C];
    avr_cycle_count_t bit = ((avr->data[ADDR_UBRR0H] & 0x0F) << 8 | avr->data[ADDR_UBRR0L]) + 1;
    bit *= (a & 0x02) ? 8 : 16;                                      /* U2X0 */
    int bits = 1 + data_bits[((b >> 2) & 1) << 2 | ((c >> 1) & 3)]   /* UCSZ02, UCSZ01:0 */
             + ((c & 0x20) ? 1 : 0) + ((c & 0x08) ? 2 : 1);          /* UPM01, USBS0 */
    if (uart0->cycles_per_byte && uart0->cycles_per_byte != bit * bits)
        uart0->cycles_per_byte = bit * bits;
}

static void connect_uart(void)
{
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && strcmp(io->kind, "uart") == 0 && ((avr_uart_t *)io)->name == '0')
            uart0 = (avr_uart_t *)io;
    if (!uart0)
        die("simavr has no USART0", 0);
    uint32_t flags = 0;   /* no console echo of the output, no usleep() on RX polling */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_output_hook, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            uart_xon_hook, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            uart_xoff_hook, NULL);
}

/* --- ADC ----------------------------------------------------------------------------------- */

/* simavr converts mV to counts as mV * 1023 / VREF, truncating; the smallest mV giving
 * `count` is the ceiling below, so each count arrives exactly. */
static void set_adc(const int counts[JOINTS])
{
    for (int i = 0; i < JOINTS; i++) {
        int c = counts[i] < 0 ? 0 : counts[i] > 1023 ? 1023 : counts[i];
        uint32_t mv = (c * VREF_MV + 1022) / 1023;
        avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + i), mv);
    }
}

/* --- running ------------------------------------------------------------------------------- */

/* The harness paces nothing itself (simavr's default sleep callback would usleep() to
 * follow the wall clock): the caller steps it against its own clock. */
static void no_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    (void)a, (void)how_long;
}

static avr_cycle_count_t step_end(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)a, (void)when, (void)param;
    return 0;   /* only there so a sleeping core wakes at the end of the step */
}

static double host_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Run the AVR up to cycle `until` (a cycle timer wakes a sleeping core there). */
static void run_until(avr_cycle_count_t until)
{
    if (until > avr->cycle)
        avr_cycle_timer_register(avr, until - avr->cycle, step_end, NULL);
    while (avr->cycle < until) {
        feed_uart();
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(proto, "error firmware %s at cycle %llu\n", state == cpu_Done ? "stopped" : "crashed",
                    (unsigned long long)avr->cycle);
            fflush(proto);
            exit(1);
        }
        check_compare_modes();
    }
    frame_uart_bytes();
}

/* Paced: wait until the wall clock reaches the chunk's simulated start. */
static void wait_for_wall(void)
{
    double sim = (double)avr->cycle / F_CPU;
    double now = host_seconds();
    if (pace_anchor < 0 || now - (pace_anchor + sim) > PACE_BEHIND_RESET_S)
        pace_anchor = now - sim;
    double wake = pace_anchor + sim;
    if (wake > now) {
        struct timespec ts;
        ts.tv_sec = (time_t)wake;
        ts.tv_nsec = (long)((wake - (double)ts.tv_sec) * 1e9);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
            ;
    }
}

static void run_step(avr_cycle_count_t target)
{
    avr_cycle_count_t start = avr->cycle;
    for (int i = 0; i < JOINTS; i++) {
        joints[i].signed_high = 0;
        joints[i].since = start;
    }
    if (pace_cycles == 0) {
        double t0 = host_seconds();
        if (!gated)
            read_pty();
        run_until(target);
        if (!gated)
            write_pty();
        run_seconds += host_seconds() - t0;
    } else {
        while (avr->cycle < target) {
            wait_for_wall();
            double t0 = host_seconds();
            read_pty();
            avr_cycle_count_t chunk = avr->cycle + pace_cycles;
            run_until(chunk < target ? chunk : target);
            write_pty();
            run_seconds += host_seconds() - t0;
        }
    }

    avr_cycle_count_t end = avr->cycle;
    double span = (double)(end - start);
    fprintf(proto, "pwm");
    for (int i = 0; i < JOINTS; i++) {
        account(&joints[i], end);
        fprintf(proto, " %.6f", span > 0 ? joints[i].signed_high / span : 0.0);
    }
    fprintf(proto, " %llu %lu\n", (unsigned long long)(end / CYCLES_PER_US), frames_out);
    fflush(proto);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: brat_simavr FIRMWARE.elf\n");
        return 2;
    }
    /* Anything the library prints goes to stderr; stdout carries only the protocol. */
    proto = fdopen(dup(STDOUT_FILENO), "w");
    dup2(STDERR_FILENO, STDOUT_FILENO);

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw))
        die("cannot read the firmware ELF", 0);
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        die("simavr has no atmega328p", 0);
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU;
    avr->vcc = avr->avcc = avr->aref = VREF_MV;
    avr->log = LOG_ERROR;
    avr->sleep = no_sleep;
    /* Pins 2 and 3 (INT0, INT1) are outputs here and mostly low. In its default "strict"
     * level-trigger mode simavr polls a low INTn pin every cycle, interrupt enabled or not,
     * which would keep the sleeping core from skipping ahead; the firmware never enables
     * INT0/INT1, so nothing observable changes. */
    avr_extint_set_strict_lvl_trig(avr, EXTINT_IRQ_OUT_INT0, 0);
    avr_extint_set_strict_lvl_trig(avr, EXTINT_IRQ_OUT_INT1, 0);

    connect_pins();
    connect_uart();
    const char *slave = open_pty();
    fprintf(proto, "pty %s\n", slave);
    fflush(proto);

    avr_cycle_count_t target = 0;
    char line[256];
    while (fgets(line, sizeof line, stdin)) {
        unsigned long us;
        int c[JOINTS];
        if (sscanf(line, "step %lu %d %d %d %d %d %d", &us, &c[0], &c[1], &c[2], &c[3], &c[4], &c[5]) == 7) {
            set_adc(c);
            target += (avr_cycle_count_t)us * CYCLES_PER_US;
            run_step(target);
        } else if (strncmp(line, "stats", 5) == 0) {
            fprintf(proto, "stats %llu %.0f\n", (unsigned long long)(avr->cycle / CYCLES_PER_US), run_seconds * 1e6);
            fflush(proto);
        } else if (sscanf(line, "pace %lu", &us) == 1) {
            pace_cycles = (avr_cycle_count_t)us * CYCLES_PER_US;
            pace_anchor = -1.0;
#ifdef __linux__
            prctl(PR_SET_TIMERSLACK, 1000UL, 0, 0, 0);   /* wake-ups within 1 us, not 50 */
#endif
            fprintf(proto, "pace %lu\n", us);
            fflush(proto);
        } else if (sscanf(line, "gate %lu", &us) == 1) {
            gated = us != 0;
            rx_gate = rx_pos;
            fprintf(proto, "gate %d\n", gated);
            fflush(proto);
        } else if (sscanf(line, "frame %lu", &us) == 1) {
            await_frame(us);
        } else if (strncmp(line, "flush", 5) == 0) {
            fprintf(proto, "flushed %zu\n", write_pty());
            fflush(proto);
        } else if (strncmp(line, "quit", 4) == 0) {
            break;
        } else {
            fprintf(proto, "error unknown command\n");
            fflush(proto);
        }
    }
    if (tx_dropped)
        fprintf(stderr, "brat_simavr: %lu bytes not read from the pty were dropped\n", tx_dropped);
    return 0;
}
