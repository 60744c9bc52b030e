/*
 * rig_ctrl: the rig controller on Linux with SocketCAN -- the worked example of a board
 * (firmware/PORTING.md). The control logic is rig_node + the portable core; this file only
 * does what a board does: clock, scheduling, CAN I/O, shutdown, with the POSIX real-time kit
 * (posix_rt/: SocketCAN adapter, stop signal, lateness histogram, SCHED_FIFO set-up).
 *
 * Real-time mode: a 1 kHz CLOCK_MONOTONIC absolute-time loop (clock_nanosleep TIMER_ABSTIME);
 * each period drains the socket, steps the node with the measured dt and sends. Lateness of
 * every wake-up goes into a histogram (p50/p99/max at exit) and CTRL_TELEM_TIMING; a wake-up
 * later than one period counts the missed periods as overruns and re-anchors the clock.
 * Lockstep mode (--lockstep): one step per PLANT_ENC_PROBE frame (the frame that closes a
 * plant tick), time = plant tick * 1 ms; if the plant falls silent for --lockstep-watchdog-ms
 * of wall time (1 s) a watchdog step advances the clock by as much so the stale checks fire.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "can_linux.h"
#include "rig_node.h"
#include "rt_hist.h"
#include "rt_setup.h"
#include "stop_signal.h"

#include "cli_args.h"
#include "rig_errno.h"

/* The portable code's errno numbers (rig_errno.h) are Linux's: checked where both are seen. */
_Static_assert(RIG_ENOENT == ENOENT && RIG_EIO == EIO && RIG_E2BIG == E2BIG &&
                   RIG_EAGAIN == EAGAIN && RIG_EINVAL == EINVAL && RIG_EDOM == EDOM &&
                   RIG_ERANGE == ERANGE && RIG_ENODATA == ENODATA && RIG_EPROTO == EPROTO &&
                   RIG_EBADMSG == EBADMSG && RIG_EMSGSIZE == EMSGSIZE &&
                   RIG_EOPNOTSUPP == EOPNOTSUPP && RIG_EALREADY == EALREADY && RIG_ESTALE == ESTALE,
               "rig_errno.h differs from <errno.h>");

static const char USAGE[] =
    "usage: rig_ctrl -c IFACE [options]\n"
    "\n"
    "The rig controller firmware on Linux/SocketCAN (frames: firmware/rig.dbc).\n"
    "  -c, --channel IFACE  SocketCAN interface, e.g. vcan0 (required)\n"
    "  --lockstep           one control step per plant tick (PLANT_ENC_PROBE frame) instead\n"
    "                       of the 1 kHz real-time clock\n"
    "  --lockstep-watchdog-ms T  lockstep: after T ms of wall time without a plant tick,\n"
    "                       advance the clock by T so the stale checks fire (10..600000,\n"
    "                       default 1000)\n"
    "  --duration-s S       stop after S seconds of wall time, 0.001..1e7 (default: run until\n"
    "                       SIGINT/SIGTERM)\n"
    "  --fault-mask HEX     faults that stop the rig, 0..ffffffff (default: all; others warn)\n"
    "  --rcvbuf BYTES       socket receive buffer to ask for, 0..1e9 (default 16777216)\n"
    "  --sensor-timeout-ms T  stale timeout of the 1 kHz sensor frames, 2..10000 (default 5); the\n"
    "                       thermocouple and heartbeat timeouts scale with it (x10, x20)\n"
    "  --host-timeout-ms T  no HOST_HEARTBEAT for T ms (wall time): the host is lost\n"
    "                       (default 300; 20..10000)\n"
    "  --no-rt              do not try SCHED_FIFO / mlockall\n"
    "  --rt-prio N          SCHED_FIFO priority, 1..99 (default 80)\n"
    "  --baseline-s S       first measure the bare 1 kHz timer loop for S s, 0..600 (reference\n"
    "                       for the jitter figures)\n"
    "  --status-s S         print a status line every S s, 0..3600 (default 0 = off)\n"
    "  -h, --help\n"
    "Exit status (README.md): 0 after a signal or --duration-s, 2 bad arguments, 3 CAN\n"
    "interface unusable or a CAN failure while running.\n";

#define PERIOD_NS RT_PERIOD_1KHZ_NS

typedef struct {
    const char *channel;
    bool lockstep;
    double duration_s;
    unsigned long fault_mask;
    long rcvbuf;
    bool rt;
    int rt_prio;
    double baseline_s;
    double status_s;
    double sensor_timeout_ms;
    double lockstep_watchdog_ms;
    double host_timeout_ms;
} args_t;

typedef struct {
    can_linux_t can;
    rig_node_t node;
    rt_hist_t late; /* [us] wake-up lateness of the control loop */
    rt_hist_t exec; /* [us] step execution time */
    uint32_t overruns;
    uint32_t window_max_us;
    uint32_t tx_full;
    uint32_t tx_errors;
    uint32_t error_frames;
    bool bus_off;
    int fatal;                   /* -errno of a CAN failure that ends the run */
    size_t sensor_chan[2];       /* receive channels of PLANT_ENC_PROBE and PLANT_ACCEL */
    uint32_t prev_sensor_age_us; /* [us] sensor_age_us at the previous step */
    bool in_fault;               /* the supervisor was in FAULT after the previous step */
    uint32_t clears_refused;     /* the supervisor's clear_refused after the previous step */
    uint32_t sensor_timeout_us;  /* [us] stale timeout of the 1 kHz sensor frames */
} board_t;

#define PROG           "rig_ctrl"
#define DURATION_MAX_S 1e7 /* [s] --duration-s, as rig bridge/log (README.md "Flag names") */

static int bad_arg(const char *what, const char *v)
{
    if (v != NULL) {
        fprintf(stderr, PROG ": %s: '%s' (see " PROG " --help)\n", what, v);
    } else {
        fprintf(stderr, PROG ": %s (see " PROG " --help)\n", what);
    }
    return RIG_EXIT_USAGE;
}

enum {
    OPT_LOCKSTEP = 256,
    OPT_DURATION_S,
    OPT_FAULT_MASK,
    OPT_RCVBUF,
    OPT_SENSOR_TIMEOUT_MS,
    OPT_NO_RT,
    OPT_RT_PRIO,
    OPT_BASELINE_S,
    OPT_STATUS_S,
    OPT_LOCKSTEP_WATCHDOG_MS,
    OPT_HOST_TIMEOUT_MS,
};

static const struct option LONG_OPTIONS[] = {
    {"channel", required_argument, NULL, 'c'},
    {"lockstep", no_argument, NULL, OPT_LOCKSTEP},
    {"lockstep-watchdog-ms", required_argument, NULL, OPT_LOCKSTEP_WATCHDOG_MS},
    {"host-timeout-ms", required_argument, NULL, OPT_HOST_TIMEOUT_MS},
    {"duration-s", required_argument, NULL, OPT_DURATION_S},
    {"fault-mask", required_argument, NULL, OPT_FAULT_MASK},
    {"rcvbuf", required_argument, NULL, OPT_RCVBUF},
    {"sensor-timeout-ms", required_argument, NULL, OPT_SENSOR_TIMEOUT_MS},
    {"no-rt", no_argument, NULL, OPT_NO_RT},
    {"rt-prio", required_argument, NULL, OPT_RT_PRIO},
    {"baseline-s", required_argument, NULL, OPT_BASELINE_S},
    {"status-s", required_argument, NULL, OPT_STATUS_S},
    {"help", no_argument, NULL, 'h'},
    {NULL, 0, NULL, 0},
};

/* One option's value; 0 or the exit status 2 after a message. */
static int parse_option(int opt, const char *v, void *user)
{
    args_t *a = user;
    long n = 0;
    int rc = 0;
    switch (opt) {
    case 'c':
        a->channel = v;
        break;
    case OPT_LOCKSTEP:
        a->lockstep = true;
        break;
    case OPT_NO_RT:
        a->rt = false;
        break;
    case OPT_DURATION_S:
        rc = cli_double(PROG, "--duration-s", v, 1e-3, DURATION_MAX_S, "s", &a->duration_s);
        break;
    case OPT_FAULT_MASK: {
        char *end = NULL;
        errno = 0;
        a->fault_mask = strtoul(v, &end, 16);
        if (v[0] == '\0' || v[0] == '-' || *end != '\0' || errno != 0 ||
            a->fault_mask > 0xFFFFFFFFuL) {
            return bad_arg("--fault-mask needs a hex number 0..ffffffff", v);
        }
        break;
    }
    case OPT_RCVBUF:
        rc = cli_long(PROG, "--rcvbuf", v, 0, 1000000000L, &a->rcvbuf);
        break;
    case OPT_RT_PRIO:
        rc = cli_long(PROG, "--rt-prio", v, 1, 99, &n);
        a->rt_prio = (int)n;
        break;
    case OPT_BASELINE_S:
        rc = cli_double(PROG, "--baseline-s", v, 0.0, 600.0, "s", &a->baseline_s);
        break;
    case OPT_SENSOR_TIMEOUT_MS:
        rc = cli_double(PROG, "--sensor-timeout-ms", v, 2.0, 10000.0, "ms", &a->sensor_timeout_ms);
        break;
    case OPT_LOCKSTEP_WATCHDOG_MS:
        rc = cli_double(PROG, "--lockstep-watchdog-ms", v, 10.0, 600000.0, "ms",
                        &a->lockstep_watchdog_ms);
        break;
    case OPT_HOST_TIMEOUT_MS:
        rc = cli_double(PROG, "--host-timeout-ms", v, 20.0, 10000.0, "ms", &a->host_timeout_ms);
        break;
    case OPT_STATUS_S:
        rc = cli_double(PROG, "--status-s", v, 0.0, 3600.0, "s", &a->status_s);
        break;
    default:
        return bad_arg("unknown option", NULL);
    }
    return rc == 0 ? 0 : RIG_EXIT_USAGE;
}

static int parse_args(int argc, char **argv, args_t *a)
{
    *a = (args_t){.fault_mask = CTRL_F_ALL,
                  .rcvbuf = 16L * 1024 * 1024,
                  .rt = true,
                  .rt_prio = 80,
                  .lockstep_watchdog_ms = 1000.0};
    static const char *const usage[] = {USAGE, NULL};
    static const cli_options_t options = {.prog = PROG,
                                          .optstring = ":c:h",
                                          .longopts = LONG_OPTIONS,
                                          .usage = usage,
                                          .parse = parse_option};
    const int rc = cli_parse_options(&options, argc, argv, a);
    if (rc != 0) {
        return rc;
    }
    if (a->channel == NULL) {
        return bad_arg("-c/--channel IFACE is required", NULL);
    }
    return 0;
}

static void hist_print(const char *what, const rt_hist_t *h)
{
    if (h->n == 0) {
        fprintf(stderr, "rig_ctrl: %s: no samples\n", what);
        return;
    }
    fprintf(stderr, "rig_ctrl: %s: n %llu, p50 %lld us, p99 %lld us, max %lld us\n", what,
            (unsigned long long)h->n, (long long)rt_hist_pct(h, 0.5),
            (long long)rt_hist_pct(h, 0.99), (long long)h->max_us);
}

static int tx_hook(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    board_t *b = user;
    const int rc = can_linux_send(&b->can, id, data, dlc);
    if (rc == -EAGAIN || rc == -ENOBUFS) {
        ++b->tx_full; /* never block in the loop: the frame is lost and counted */
    } else if (rc < 0) {
        ++b->tx_errors;
        if (rc == -ENETDOWN || rc == -ENXIO || rc == -ENODEV) {
            b->fatal = rc;
        }
    }
    return rc;
}

/* [us] Age of the older of the two 1 kHz sensor channels (PLANT_ENC_PROBE, PLANT_ACCEL) at
 * now_us: since the last frame the node accepted on it, the quantity its sensor timeout
 * judges; 0 before both have been heard. */
static uint32_t sensor_age_us(const board_t *b, uint32_t now_us)
{
    uint32_t age_us = 0u;
    for (size_t i = 0; i < 2u; i++) {
        uint32_t a;
        if (!rig_e2e_rx_age_us(&b->node.rx, b->sensor_chan[i], now_us, &a)) {
            return 0u;
        }
        age_us = a > age_us ? a : age_us;
    }
    return age_us;
}

/* After each step: on the step that enters FAULT, one line with what the firmware decided in
 * its own clock and steps (the age of the sensor frames at this step and at the one before,
 * against the sensor timeout), so a test can tell that decision from the delays the machine
 * added before the step ran; on a step that refused CLEAR_FAULTS, one line with the causes
 * that were present. */
static void note_fault(board_t *b, uint32_t now_us, uint64_t steps)
{
    const supervisor_t *sup = &b->node.ctrl.sup;
    const bool fault = sup->state == CTRL_STATE_FAULT;
    const uint32_t age_us = sensor_age_us(b, now_us);
    if (fault && !b->in_fault) {
        fprintf(stderr,
                "rig_ctrl: FAULT 0x%04x at step %llu: plant sensor frames %u us old at this "
                "step, %u us at the step before (sensor timeout %u us)\n",
                (unsigned)sup->faults, (unsigned long long)steps, age_us, b->prev_sensor_age_us,
                b->sensor_timeout_us);
    }
    if (sup->clear_refused != b->clears_refused) {
        const uint32_t mask = b->node.ctrl.cal.fault_mask | CTRL_F_ESTOP; /* as the supervisor */
        fprintf(stderr,
                "rig_ctrl: CLEAR_FAULTS refused at step %llu: causes 0x%08x present (fault mask "
                "0x%08x); plant sensor frames %u us old\n",
                (unsigned long long)steps, (unsigned)(b->node.ctrl.causes & mask), (unsigned)mask,
                age_us);
        b->clears_refused = sup->clear_refused;
    }
    b->in_fault = fault;
    b->prev_sensor_age_us = age_us;
}

/* Drain the socket into the node; in lockstep, step on each closing frame. */
static void drain(board_t *b, uint32_t *now_us, bool lockstep, uint64_t *steps)
{
    can_linux_frame_t f;
    for (;;) {
        const int rc = can_linux_recv(&b->can, &f);
        if (rc == 0) {
            return;
        }
        if (rc < 0) {
            if (rc != -EINTR) {
                b->fatal = rc;
            }
            return;
        }
        if (f.error) {
            ++b->error_frames;
            if (f.bus_off && !b->bus_off) {
                fprintf(stderr,
                        "rig_ctrl: CAN controller is bus-off: the rig goes to FAULT "
                        "(CAN_ERRORS); outputs are zero until the bus recovers and faults are "
                        "cleared\n");
                b->bus_off = true;
            }
            if (f.err_bits & 0x100u /* CAN_ERR_RESTARTED */) {
                b->bus_off = false;
            }
            rig_node_set_bus_off(&b->node, b->bus_off);
            continue;
        }
        if (lockstep) { /* plant time drives the node; the host runs on the wall clock */
            rig_node_set_host_clock(&b->node, (uint32_t)(rt_mono_ns() / 1000));
        }
        const int r = rig_node_rx(&b->node, f.id, f.data, f.dlc, *now_us);
        if (r == RIG_NODE_TICK && lockstep) {
            const int64_t t0 = rt_mono_ns();
            *now_us = rig_node_tick_time_us(&b->node);
            rig_node_set_timing(&b->node, b->overruns, b->window_max_us, b->can.rxq_drops);
            rig_node_step(&b->node, *now_us, 0.001f);
            rt_hist_add(&b->exec, (rt_mono_ns() - t0) / 1000);
            ++*steps;
            note_fault(b, *now_us, *steps);
        }
    }
}

/* The bare 1 kHz timer loop for `seconds`: the reference the control loop's lateness is
 * judged against (what this machine's scheduler does to a loop that does nothing). */
static void baseline(double seconds)
{
    static rt_hist_t h;
    int64_t next = rt_mono_ns();
    const int64_t end = next + (int64_t)(seconds * 1e9);
    while (!stop_signal_requested() && next < end) {
        next += PERIOD_NS;
        if (rt_sleep_until(next) == -EINTR) {
            continue;
        }
        rt_hist_add(&h, (rt_mono_ns() - next) / 1000);
    }
    hist_print("bare timer loop lateness", &h);
}

static const char *open_hint(int rc)
{
    switch (-rc) {
    case EAFNOSUPPORT:
        return "this kernel has no SocketCAN (AF_CAN); run inside the project's VM "
               "(scripts/vm/) or on a kernel with can, can-raw and vcan";
    case ENODEV:
        return "no such interface; create it, e.g. `ip link add dev vcan0 type vcan && ip link "
               "set up vcan0`";
    case ENETDOWN:
        return "the interface is down; `ip link set up IFACE`";
    case EPERM:
    case EACCES:
        return "permission denied";
    default:
        return "cannot open the CAN socket";
    }
}

static void print_status(const board_t *b, uint64_t steps, bool with_overruns)
{
    fprintf(stderr, "rig_ctrl: steps %llu state %u faults 0x%04x speed %.3f Hz",
            (unsigned long long)steps, (unsigned)b->node.ctrl.sup.state,
            (unsigned)b->node.ctrl.sup.faults, (double)b->node.ctrl.speed_hz);
    if (with_overruns) {
        fprintf(stderr, " overruns %u", b->overruns);
    }
    fputc('\n', stderr);
}

/* Lockstep: one step per closing plant frame; if the plant falls silent for the watchdog time
 * (wall clock), a watchdog step advances the clock by as much so the stale checks fire. */
static uint64_t run_lockstep(board_t *b, const args_t *a, int64_t t_end)
{
    int64_t next_status = rt_mono_ns() + (int64_t)(a->status_s * 1e9);
    uint64_t steps = 0;
    uint32_t now_us = 0;
    int64_t last_frame = rt_mono_ns();
    const int64_t watchdog_ns = (int64_t)(a->lockstep_watchdog_ms * 1e6);
    const uint32_t watchdog_us = (uint32_t)(a->lockstep_watchdog_ms * 1e3);
    while (!stop_signal_requested() && b->fatal == 0 && (t_end == 0 || rt_mono_ns() < t_end)) {
        const int w = can_linux_wait(&b->can, 100000);
        if (w < 0 && w != -EINTR) {
            b->fatal = w;
            break;
        }
        const uint64_t before = steps;
        if (w > 0) {
            drain(b, &now_us, true, &steps);
        }
        const int64_t t = rt_mono_ns();
        if (steps != before) {
            last_frame = t;
        } else if (t - last_frame >= watchdog_ns) {
            now_us += watchdog_us; /* plant silent: let the stale checks fire */
            rig_node_set_host_clock(&b->node, (uint32_t)(t / 1000));
            rig_node_step(&b->node, now_us, 0.001f);
            note_fault(b, now_us, steps);
            last_frame = t;
        }
        if (a->status_s > 0.0 && t >= next_status) {
            next_status += (int64_t)(a->status_s * 1e9);
            print_status(b, steps, false);
        }
    }
    return steps;
}

/* Real time: the 1 kHz absolute-time loop; each period drains the socket, steps the node
 * with the measured dt and sends. A wake-up later than one period counts the missed periods
 * as overruns and re-anchors the clock (missed periods are not made up). */
static uint64_t run_realtime(board_t *b, const args_t *a, int64_t t_start, int64_t t_end)
{
    int64_t next_status = t_start + (int64_t)(a->status_s * 1e9);
    uint64_t steps = 0;
    uint32_t now_us = 0;
    int64_t next = rt_mono_ns();
    int64_t prev = next;
    int64_t window_end = next + 100 * PERIOD_NS;
    while (!stop_signal_requested() && b->fatal == 0 && (t_end == 0 || next < t_end)) {
        next += PERIOD_NS;
        if (rt_sleep_until(next) == -EINTR) {
            continue;
        }
        const int64_t wake = rt_mono_ns();
        const int64_t late_us = (wake - next) / 1000;
        rt_hist_add(&b->late, late_us);
        if ((uint32_t)late_us > b->window_max_us) {
            b->window_max_us = (uint32_t)late_us;
        }
        if (wake - next >= PERIOD_NS) {
            b->overruns += (uint32_t)((wake - next) / PERIOD_NS);
            next = wake;
        }
        now_us = (uint32_t)((wake - t_start) / 1000);
        drain(b, &now_us, false, &steps);
        rig_node_set_timing(&b->node, b->overruns, b->window_max_us, b->can.rxq_drops);
        const float dt = (float)((double)(wake - prev) * 1e-9);
        prev = wake;
        rig_node_step(&b->node, now_us, dt > 0.05f ? 0.05f : dt);
        rt_hist_add(&b->exec, (rt_mono_ns() - wake) / 1000);
        ++steps;
        note_fault(b, now_us, steps);
        if (wake >= window_end) {
            window_end = wake + 100 * PERIOD_NS;
            b->window_max_us = 0;
        }
        if (a->status_s > 0.0 && wake >= next_status) {
            next_status += (int64_t)(a->status_s * 1e9);
            print_status(b, steps, true);
        }
    }
    return steps;
}

/* Open the bus with the controller's kernel filters; 0 or the exit status 3. */
static int open_bus(board_t *b, const args_t *a)
{
    static const can_linux_filter_t filters[] = {
        {RIG_ID_HOST_ESTOP, 0x7FFu},
        {RIG_ID_PLANT_STATUS, 0x7FFu},
        {RIG_ID_HOST_HEARTBEAT, 0x7FFu},
        {0x110u, 0x7F0u}, /* PLANT_ENC_PROBE, PLANT_ACCEL, PLANT_THERMO (+ unknowns 0x11x) */
        {0x200u, 0x7F0u}, /* HOST_CMD, _SETPOINT, _SCHED_ENTRY/COMMIT (+ unknowns 0x20x) */
    };
    const int rc = can_linux_open(&b->can, a->channel, filters, sizeof filters / sizeof filters[0],
                                  (int)a->rcvbuf, CAN_LINUX_ERROR_FRAMES);
    if (rc != 0) {
        fprintf(stderr, "rig_ctrl: %s: %s (%s)\n", a->channel, open_hint(rc), strerror(-rc));
        return RIG_EXIT_RUNTIME;
    }
    fprintf(stderr, "rig_ctrl: %s open, receive buffer %d bytes (asked %ld)%s\n", a->channel,
            b->can.rcvbuf_bytes, a->rcvbuf,
            b->can.rcvbuf_bytes < a->rcvbuf ? " -- capped by net.core.rmem_max" : "");
    return 0;
}

/* Zero actuator commands first (waiting briefly for room in the tx queue), then the exit
 * summary and histograms; the exit status (0, or 4 after a CAN failure). */
static int shut_down(board_t *b, const args_t *a, uint64_t steps)
{
    for (int attempt = 0; attempt < 3; ++attempt) {
        const uint32_t fails = b->node.tx_fail;
        rig_node_send_safe(&b->node);
        if (b->node.tx_fail == fails) {
            break;
        }
        (void)can_linux_wait_tx(&b->can, 10000);
    }
    if (stop_signal_requested()) {
        fprintf(stderr, "rig_ctrl: %s: zero actuator commands sent, stopping\n",
                strsignal(stop_signal_number()));
    }
    const rig_e2e_counters_t *k = &b->node.rx.cnt;
    fprintf(stderr,
            "rig_ctrl: %llu steps, state %u, faults 0x%04x, warnings 0x%04x; rx accepted %u, "
            "wrong DLC %u, bad CRC %u, repeated %u, skipped %u (lost %u), unknown ID %u, stale "
            "%u, decode %u; kernel rx drops (SO_RXQ_OVFL) %u; tx frames %u, tx queue full %u, "
            "tx errors %u; error frames %u; overruns %u\n",
            (unsigned long long)steps, (unsigned)b->node.ctrl.sup.state,
            (unsigned)b->node.ctrl.sup.faults, (unsigned)b->node.ctrl.sup.warnings, k->accepted,
            k->wrong_dlc, k->bad_crc, k->repeated, k->skipped, k->lost, k->unknown_id, k->stale,
            b->node.decode_errors, b->can.rxq_drops, b->node.tx_frames, b->tx_full, b->tx_errors,
            b->error_frames, b->overruns);
    if (!a->lockstep) {
        hist_print("control loop wake-up lateness", &b->late);
    }
    hist_print("step execution time", &b->exec);
    can_linux_close(&b->can);
    if (b->fatal != 0) {
        fprintf(stderr, "rig_ctrl: %s: CAN failure: %s\n", a->channel, strerror(-b->fatal));
        return RIG_EXIT_RUNTIME;
    }
    return 0;
}

int main(int argc, char **argv)
{
    args_t a;
    int rc = parse_args(argc, argv, &a);
    if (rc != 0) {
        return rc;
    }
    static board_t b;
    rc = open_bus(&b, &a);
    if (rc != 0) {
        return rc;
    }
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.fault_mask = (uint32_t)a.fault_mask;
    if (a.host_timeout_ms > 0.0) {
        cal.host_timeout_us = (uint32_t)(a.host_timeout_ms * 1000.0);
    }
    const rig_node_io_t io = {.tx = tx_hook, .user = &b};
    if (rig_node_init(&b.node, &cal, &io, a.lockstep) != 0) {
        fprintf(stderr, "rig_ctrl: controller init failed\n");
        return RIG_EXIT_RUNTIME;
    }
    const int enc = rig_e2e_rx_find(&b.node.rx, RIG_ID_PLANT_ENC_PROBE);
    const int accel = rig_e2e_rx_find(&b.node.rx, RIG_ID_PLANT_ACCEL);
    if (enc < 0 || accel < 0) {
        fprintf(stderr, "rig_ctrl: the node receives no PLANT_ENC_PROBE or PLANT_ACCEL\n");
        return RIG_EXIT_RUNTIME;
    }
    b.sensor_chan[0] = (size_t)enc;
    b.sensor_chan[1] = (size_t)accel;
    b.sensor_timeout_us = RIG_NODE_SENSOR_TMO_US;
    if (a.sensor_timeout_ms > 0.0) {
        const uint32_t us = (uint32_t)(a.sensor_timeout_ms * 1000.0);
        (void)rig_node_set_timeouts(&b.node, us, 10u * us, 20u * us);
        b.sensor_timeout_us = us;
    }
    stop_signal_install();
    if (a.rt) {
        (void)rt_setup_realtime("rig_ctrl", a.rt_prio);
    } else {
        fprintf(stderr, "rig_ctrl: --no-rt: normal scheduling, memory not locked\n");
    }
    if (a.baseline_s > 0.0) {
        baseline(a.baseline_s);
    }
    const int64_t t_start = rt_mono_ns();
    const int64_t t_end = a.duration_s > 0.0 ? t_start + (int64_t)(a.duration_s * 1e9) : 0;
    const uint64_t steps =
        a.lockstep ? run_lockstep(&b, &a, t_end) : run_realtime(&b, &a, t_start, t_end);
    return shut_down(&b, &a, steps);
}
