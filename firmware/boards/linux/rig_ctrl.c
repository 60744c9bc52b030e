/*
 * rig_ctrl: the rig controller on Linux with SocketCAN -- the worked example of a board
 * (firmware/PORTING.md). The control logic is rig_node + the portable core; this file only
 * does what a board does: clock, scheduling, CAN I/O through can_linux.c, shutdown.
 *
 * Real-time mode: a 1 kHz CLOCK_MONOTONIC absolute-time loop (clock_nanosleep TIMER_ABSTIME);
 * each period drains the socket, steps the node with the measured dt and sends. Lateness of
 * every wake-up goes into a histogram (p50/p99/max at exit) and CTRL_TELEM_TIMING; a wake-up
 * later than one period counts the missed periods as overruns and re-anchors the clock.
 * Lockstep mode (--lockstep): one step per PLANT_ENC_PROBE frame (the frame that closes a
 * plant tick), time = plant tick * 1 ms; if the plant falls silent for 1 s of wall time a
 * watchdog step advances the clock by 1 s so the stale checks fire.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "can_linux.h"
#include "rig_node.h"

static const char USAGE[] =
    "usage: rig_ctrl --can IFACE [options]\n"
    "\n"
    "The rig controller firmware on Linux/SocketCAN (frames: firmware/rig.dbc).\n"
    "  --can IFACE          CAN interface, e.g. vcan0 (required)\n"
    "  --lockstep           one control step per plant tick (PLANT_ENC_PROBE frame) instead\n"
    "                       of the 1 kHz real-time clock\n"
    "  --duration-s S       stop after S seconds of wall time (default: run until SIGINT/TERM)\n"
    "  --fault-mask HEX     faults that stop the rig (default: all; others warn)\n"
    "  --rcvbuf BYTES       socket receive buffer to ask for (default 16777216)\n"
    "  --sensor-timeout-ms T  stale timeout of the 1 kHz sensor frames (default 5); the\n"
    "                       thermocouple and heartbeat timeouts scale with it (x10, x20)\n"
    "  --host-timeout-ms T  no HOST_HEARTBEAT for T ms (wall time): the host is lost\n"
    "                       (default 300; 20..10000)\n"
    "  --no-rt              do not try SCHED_FIFO / mlockall\n"
    "  --rt-prio N          SCHED_FIFO priority (default 80)\n"
    "  --baseline-s S       first measure the bare 1 kHz timer loop for S s (reference for\n"
    "                       the jitter figures)\n"
    "  --status-s S         print a status line every S s (default 0 = off)\n"
    "  --help\n"
    "Exit status: 0 after a signal or --duration-s, 2 bad arguments, 3 CAN interface\n"
    "unusable, 4 CAN failure while running.\n";

#define PERIOD_NS 1000000L
#define HIST_US   20000

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    g_stop = sig;
}

typedef struct {
    const char *iface;
    bool lockstep;
    double duration_s;
    unsigned long fault_mask;
    long rcvbuf;
    bool rt;
    int rt_prio;
    double baseline_s;
    double status_s;
    double sensor_timeout_ms;
    double host_timeout_ms;
} args_t;

typedef struct {
    uint32_t hist[HIST_US + 1]; /* [us] wake-up lateness histogram, last bin = overflow */
    uint64_t n;
    uint32_t max_us;
} hist_t;

typedef struct {
    can_linux_t can;
    rig_node_t node;
    hist_t late;
    hist_t exec;
    uint32_t overruns;
    uint32_t window_max_us;
    uint32_t tx_full;
    uint32_t tx_errors;
    uint32_t error_frames;
    bool bus_off;
    int fatal; /* -errno of a CAN failure that ends the run */
} board_t;

static int bad_arg(const char *what, const char *v)
{
    fprintf(stderr, "rig_ctrl: %s%s%s%s\n(see rig_ctrl --help)\n", what, v ? ": '" : "", v ? v : "",
            v ? "'" : "");
    return 2;
}

static bool parse_num(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    *v = strtod(s, &end);
    return s[0] != '\0' && *end == '\0' && errno == 0 && isfinite(*v);
}

static int parse_args(int argc, char **argv, args_t *a)
{
    *a = (args_t){.fault_mask = CTRL_F_ALL, .rcvbuf = 16L * 1024 * 1024, .rt = true, .rt_prio = 80};
    for (int i = 1; i < argc; ++i) {
        const char *o = argv[i];
        if (strcmp(o, "--help") == 0 || strcmp(o, "-h") == 0) {
            fputs(USAGE, stdout);
            exit(0);
        }
        if (strcmp(o, "--lockstep") == 0) {
            a->lockstep = true;
            continue;
        }
        if (strcmp(o, "--no-rt") == 0) {
            a->rt = false;
            continue;
        }
        static const char *const with_value[] = {
            "--can",        "--duration-s", "--fault-mask",        "--rcvbuf",         "--rt-prio",
            "--baseline-s", "--status-s",   "--sensor-timeout-ms", "--host-timeout-ms"};
        bool known = false;
        for (size_t j = 0; j < sizeof with_value / sizeof with_value[0]; ++j) {
            known = known || strcmp(o, with_value[j]) == 0;
        }
        if (!known) {
            return bad_arg("unknown option", o);
        }
        if (i + 1 >= argc) {
            return bad_arg("option needs a value", o);
        }
        const char *v = argv[++i];
        double d;
        if (strcmp(o, "--can") == 0) {
            a->iface = v;
        } else if (strcmp(o, "--duration-s") == 0) {
            if (!parse_num(v, &d) || d <= 0.0) {
                return bad_arg("--duration-s needs a positive number", v);
            }
            a->duration_s = d;
        } else if (strcmp(o, "--fault-mask") == 0) {
            char *end = NULL;
            errno = 0;
            a->fault_mask = strtoul(v, &end, 16);
            if (v[0] == '\0' || *end != '\0' || errno != 0 || a->fault_mask > 0xFFFFFFFFuL) {
                return bad_arg("--fault-mask needs a hex number <= ffffffff", v);
            }
        } else if (strcmp(o, "--rcvbuf") == 0) {
            if (!parse_num(v, &d) || d < 0.0 || d > 1.0e9) {
                return bad_arg("--rcvbuf needs a byte count", v);
            }
            a->rcvbuf = (long)d;
        } else if (strcmp(o, "--rt-prio") == 0) {
            if (!parse_num(v, &d) || d < 1.0 || d > 99.0) {
                return bad_arg("--rt-prio needs 1..99", v);
            }
            a->rt_prio = (int)d;
        } else if (strcmp(o, "--baseline-s") == 0) {
            if (!parse_num(v, &d) || d < 0.0 || d > 600.0) {
                return bad_arg("--baseline-s needs 0..600", v);
            }
            a->baseline_s = d;
        } else if (strcmp(o, "--sensor-timeout-ms") == 0) {
            if (!parse_num(v, &d) || d < 2.0 || d > 10000.0) {
                return bad_arg("--sensor-timeout-ms needs 2..10000", v);
            }
            a->sensor_timeout_ms = d;
        } else if (strcmp(o, "--host-timeout-ms") == 0) {
            if (!parse_num(v, &d) || d < 20.0 || d > 10000.0) {
                return bad_arg("--host-timeout-ms needs 20..10000", v);
            }
            a->host_timeout_ms = d;
        } else if (strcmp(o, "--status-s") == 0) {
            if (!parse_num(v, &d) || d < 0.0) {
                return bad_arg("--status-s needs a number >= 0", v);
            }
            a->status_s = d;
        } else {
            --i;
            return bad_arg("unknown option", o);
        }
    }
    if (a->iface == NULL) {
        return bad_arg("--can IFACE is required", NULL);
    }
    return 0;
}

static int64_t ns_of(const struct timespec *t)
{
    return (int64_t)t->tv_sec * 1000000000LL + t->tv_nsec;
}

static struct timespec ts_of(int64_t ns)
{
    return (struct timespec){.tv_sec = (time_t)(ns / 1000000000LL),
                             .tv_nsec = (long)(ns % 1000000000LL)};
}

static int64_t now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return ns_of(&t);
}

static void hist_add(hist_t *h, int64_t us)
{
    const uint32_t u = us < 0 ? 0u : (us > HIST_US ? (uint32_t)HIST_US : (uint32_t)us);
    ++h->hist[u];
    ++h->n;
    if (u > h->max_us) {
        h->max_us = u;
    }
}

static uint32_t hist_pct(const hist_t *h, double p)
{
    const uint64_t want = (uint64_t)ceil(p * (double)h->n);
    uint64_t acc = 0;
    for (uint32_t i = 0; i <= HIST_US; ++i) {
        acc += h->hist[i];
        if (acc >= want && acc > 0) {
            return i;
        }
    }
    return h->max_us;
}

static void hist_print(const char *what, const hist_t *h)
{
    if (h->n == 0) {
        fprintf(stderr, "rig_ctrl: %s: no samples\n", what);
        return;
    }
    fprintf(stderr, "rig_ctrl: %s: n %llu, p50 %u us, p99 %u us, max %u%s us\n", what,
            (unsigned long long)h->n, hist_pct(h, 0.5), hist_pct(h, 0.99), h->max_us,
            h->max_us >= HIST_US ? "+" : "");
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
            rig_node_set_host_clock(&b->node, (uint32_t)(now_ns() / 1000));
        }
        const int r = rig_node_rx(&b->node, f.id, f.data, f.dlc, *now_us);
        if (r == RIG_NODE_TICK && lockstep) {
            const int64_t t0 = now_ns();
            *now_us = rig_node_tick_time_us(&b->node);
            rig_node_set_timing(&b->node, b->overruns, b->window_max_us, b->can.rxq_drops);
            rig_node_step(&b->node, *now_us, 0.001f);
            hist_add(&b->exec, (now_ns() - t0) / 1000);
            ++*steps;
        }
    }
}

static void go_realtime(const args_t *a)
{
    if (!a->rt) {
        fprintf(stderr, "rig_ctrl: --no-rt: normal scheduling, memory not locked\n");
        return;
    }
    const struct sched_param sp = {.sched_priority = a->rt_prio};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        fprintf(stderr,
                "rig_ctrl: warning: no real-time priority (SCHED_FIFO %d: %s); timing will "
                "jitter more\n",
                a->rt_prio, strerror(errno));
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr, "rig_ctrl: warning: memory not locked (mlockall: %s)\n", strerror(errno));
    }
}

static void baseline(double seconds)
{
    static hist_t h;
    int64_t next = now_ns();
    const int64_t end = next + (int64_t)(seconds * 1e9);
    while (!g_stop && next < end) {
        next += PERIOD_NS;
        const struct timespec ts = ts_of(next);
        if (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
            continue;
        }
        hist_add(&h, (now_ns() - next) / 1000);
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

int main(int argc, char **argv)
{
    args_t a;
    int rc = parse_args(argc, argv, &a);
    if (rc != 0) {
        return rc;
    }
    static board_t b;
    static const can_linux_filter_t filters[] = {
        {RIG_ID_HOST_ESTOP, 0x7FFu},
        {RIG_ID_PLANT_STATUS, 0x7FFu},
        {RIG_ID_HOST_HEARTBEAT, 0x7FFu},
        {0x110u, 0x7F0u}, /* PLANT_ENC_PROBE, PLANT_ACCEL, PLANT_THERMO (+ unknowns 0x11x) */
        {0x200u, 0x7F0u}, /* HOST_CMD, _SETPOINT, _SCHED_ENTRY/COMMIT (+ unknowns 0x20x) */
    };
    rc = can_linux_open(&b.can, a.iface, filters, sizeof filters / sizeof filters[0], (int)a.rcvbuf,
                        CAN_LINUX_ERROR_FRAMES);
    if (rc != 0) {
        fprintf(stderr, "rig_ctrl: %s: %s (%s)\n", a.iface, open_hint(rc), strerror(-rc));
        return 3;
    }
    fprintf(stderr, "rig_ctrl: %s open, receive buffer %d bytes (asked %ld)%s\n", a.iface,
            b.can.rcvbuf_bytes, a.rcvbuf,
            b.can.rcvbuf_bytes < a.rcvbuf ? " -- capped by net.core.rmem_max" : "");
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.fault_mask = (uint32_t)a.fault_mask;
    if (a.host_timeout_ms > 0.0) {
        cal.host_timeout_us = (uint32_t)(a.host_timeout_ms * 1000.0);
    }
    const rig_node_io_t io = {.tx = tx_hook, .user = &b};
    if (rig_node_init(&b.node, &cal, &io, a.lockstep) != 0) {
        fprintf(stderr, "rig_ctrl: controller init failed\n");
        return 3;
    }
    if (a.sensor_timeout_ms > 0.0) {
        const uint32_t us = (uint32_t)(a.sensor_timeout_ms * 1000.0);
        (void)rig_node_set_timeouts(&b.node, us, 10u * us, 20u * us);
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    go_realtime(&a);
    if (a.baseline_s > 0.0) {
        baseline(a.baseline_s);
    }

    const int64_t t_start = now_ns();
    const int64_t t_end = a.duration_s > 0.0 ? t_start + (int64_t)(a.duration_s * 1e9) : 0;
    int64_t next_status = t_start + (int64_t)(a.status_s * 1e9);
    uint64_t steps = 0;
    uint32_t now_us = 0;
    if (a.lockstep) {
        int64_t last_frame = now_ns();
        while (!g_stop && b.fatal == 0 && (t_end == 0 || now_ns() < t_end)) {
            const int w = can_linux_wait(&b.can, 100000);
            if (w < 0 && w != -EINTR) {
                b.fatal = w;
                break;
            }
            const uint64_t before = steps;
            if (w > 0) {
                drain(&b, &now_us, true, &steps);
            }
            const int64_t t = now_ns();
            if (steps != before) {
                last_frame = t;
            } else if (t - last_frame >= 1000000000LL) {
                now_us += 1000000u; /* plant silent for 1 s: let the stale checks fire */
                rig_node_set_host_clock(&b.node, (uint32_t)(t / 1000));
                rig_node_step(&b.node, now_us, 0.001f);
                last_frame = t;
            }
            if (a.status_s > 0.0 && t >= next_status) {
                next_status += (int64_t)(a.status_s * 1e9);
                fprintf(stderr, "rig_ctrl: steps %llu state %u faults 0x%04x speed %.3f Hz\n",
                        (unsigned long long)steps, (unsigned)b.node.ctrl.sup.state,
                        (unsigned)b.node.ctrl.sup.faults, (double)b.node.ctrl.speed_hz);
            }
        }
    } else {
        int64_t next = now_ns();
        int64_t prev = next;
        int64_t window_end = next + 100 * PERIOD_NS;
        while (!g_stop && b.fatal == 0 && (t_end == 0 || next < t_end)) {
            next += PERIOD_NS;
            const struct timespec ts = ts_of(next);
            const int s = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
            if (s == EINTR) {
                continue;
            }
            const int64_t wake = now_ns();
            const int64_t late_us = (wake - next) / 1000;
            hist_add(&b.late, late_us);
            if ((uint32_t)late_us > b.window_max_us) {
                b.window_max_us = (uint32_t)late_us;
            }
            if (wake - next >= PERIOD_NS) {
                b.overruns += (uint32_t)((wake - next) / PERIOD_NS);
                next = wake; /* re-anchor: missed periods are not made up */
            }
            now_us = (uint32_t)((wake - t_start) / 1000);
            drain(&b, &now_us, false, &steps);
            rig_node_set_timing(&b.node, b.overruns, b.window_max_us, b.can.rxq_drops);
            const float dt = (float)((double)(wake - prev) * 1e-9);
            prev = wake;
            rig_node_step(&b.node, now_us, dt > 0.05f ? 0.05f : dt);
            hist_add(&b.exec, (now_ns() - wake) / 1000);
            ++steps;
            if (wake >= window_end) {
                window_end = wake + 100 * PERIOD_NS;
                b.window_max_us = 0;
            }
            if (a.status_s > 0.0 && wake >= next_status) {
                next_status += (int64_t)(a.status_s * 1e9);
                fprintf(stderr,
                        "rig_ctrl: steps %llu state %u faults 0x%04x speed %.3f Hz overruns %u\n",
                        (unsigned long long)steps, (unsigned)b.node.ctrl.sup.state,
                        (unsigned)b.node.ctrl.sup.faults, (double)b.node.ctrl.speed_hz, b.overruns);
            }
        }
    }

    /* shutdown: zero actuator commands first, waiting briefly for room in the tx queue */
    for (int attempt = 0; attempt < 3; ++attempt) {
        const uint32_t fails = b.node.tx_fail;
        rig_node_send_safe(&b.node);
        if (b.node.tx_fail == fails) {
            break;
        }
        (void)can_linux_wait_tx(&b.can, 10000);
    }
    if (g_stop) {
        fprintf(stderr, "rig_ctrl: %s: zero actuator commands sent, stopping\n", strsignal(g_stop));
    }
    const rig_e2e_counters_t *k = &b.node.rx.cnt;
    fprintf(stderr,
            "rig_ctrl: %llu steps, state %u, faults 0x%04x, warnings 0x%04x; rx accepted %u, "
            "wrong DLC %u, bad CRC %u, repeated %u, skipped %u (lost %u), unknown ID %u, stale "
            "%u, decode %u; kernel rx drops (SO_RXQ_OVFL) %u; tx frames %u, tx queue full %u, "
            "tx errors %u; error frames %u; overruns %u\n",
            (unsigned long long)steps, (unsigned)b.node.ctrl.sup.state,
            (unsigned)b.node.ctrl.sup.faults, (unsigned)b.node.ctrl.sup.warnings, k->accepted,
            k->wrong_dlc, k->bad_crc, k->repeated, k->skipped, k->lost, k->unknown_id, k->stale,
            b.node.decode_errors, b.can.rxq_drops, b.node.tx_frames, b.tx_full, b.tx_errors,
            b.error_frames, b.overruns);
    if (!a.lockstep) {
        hist_print("control loop wake-up lateness", &b.late);
    }
    hist_print("step execution time", &b.exec);
    can_linux_close(&b.can);
    if (b.fatal != 0) {
        fprintf(stderr, "rig_ctrl: %s: CAN failure: %s\n", a.iface, strerror(-b.fatal));
        return 4;
    }
    return 0;
}
