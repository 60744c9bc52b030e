/*
 * rig_node - the controller as a CAN node: frames in, ctrl_step(), frames out.
 *
 * Portable like the core (no OS header, no allocation, time injected). A board owns one
 * rig_node_t and
 *   - hands every received frame to rig_node_rx() (from its CAN driver queue or ISR context
 *     that is serialised with the step),
 *   - calls rig_node_step() once per control period: every 1 ms from its timer (real-time
 *     mode), or once per frame for which rig_node_rx() returned RIG_NODE_TICK (lockstep),
 *   - provides the transmit function in rig_node_io_t (must not block; a full queue returns a
 *     negative code, which is counted in tx_fail).
 *
 * Time: now_us is the board's microsecond clock (wrapping uint32). In lockstep the board may
 * use rig_node_tick_time_us(): plant tick * 1000, so the E2E timeouts run in plant time.
 *
 * Receive: rig_e2e validation (rig_e2e.h) with the timeouts of firmware/README.md, then
 * rig_proto decoding; a frame that decodes out of range counts in decode_errors. The 12-bit
 * encoder is extended to 32 bits. HOST_CMD frames are queued (RIG_NODE_CMD_QUEUE deep, one
 * applied per step, overflow counted); HOST_SETPOINT keeps the newest. HOST_ESTOP with EStop=1
 * asserts the e-stop for RIG_NODE_ESTOP_HOLD_US after the last such frame.
 *
 * Host command path (firmware/README.md, "Host command path"):
 *   - stop and e-stop win: a HOST_CMD with Request STOP and a HOST_ESTOP with EStop=1 are
 *     accepted on any alive counter (rig_e2e_rx_accept_any), never rate-limited and never
 *     queued: a STOP is applied at the next step and drops the commands queued before it
 *     (counted in cmd_superseded);
 *   - the other host frames (HOST_CMD, HOST_SETPOINT, HOST_SCHED_*, HOST_ESTOP with EStop=0)
 *     follow the strict counter rule (a jump is refused: no replayed older frame is taken)
 *     and never go stale; a HOST_HEARTBEAT with a new Session resynchronises them (the host
 *     restarted: its next frame on each channel is accepted with any counter) when the
 *     current session is silent (no heartbeat for cal.host_timeout_us), or, while it is
 *     live, once per host timeout (a restart faster than the timeout);
 *   - two live sessions: a heartbeat of the session a restart replaced, or a second session
 *     change within cal.host_timeout_us of the last, while the current session is live, is a
 *     conflict (a second host, a forger): it resynchronises nothing, refreshes no host
 *     timeout, is counted in session_conflicts and raises CTRL_F_HOST_SESSION until no
 *     conflicting heartbeat came for cal.host_timeout_us;
 *   - rate limit: the non-stop host frames draw on a token bucket of cal.host_cmd_burst
 *     frames refilled at cal.host_cmd_rate_hz; a frame beyond it is refused
 *     (RIG_NODE_ERR_RATE, counted in cmd_rate_dropped) and raises CTRL_F_CMD_RATE in the
 *     next step;
 *   - host heartbeat: no HOST_HEARTBEAT for cal.host_timeout_us (on the host clock: the
 *     board's wall clock given with rig_node_set_host_clock, else now_us) -> ctrl input
 *     host_lost; the next heartbeat is then taken on any counter.
 *
 * HOST_SCHED_ENTRY / HOST_SCHED_COMMIT go straight to the core's schedule (ctrl_sched_entry,
 * ctrl_sched_op); one that fails to decode is counted there too (ctrl_sched_bad_frame).
 *
 * Transmit per step (schedule s = the extended plant tick mod 100 in lockstep, the step count
 * mod 100 otherwise; kept modulo 100 so the 10/20/100-step cycles never skip a beat when the
 * 16-bit wire tick wraps, as 65536 is no multiple of 10):
 *   CTRL_MOTOR every step (Tick = last closing tick), CTRL_HEATER when s % 10 == 0 (before
 *   the motor frame), CTRL_TELEM_SPEED/CHAMBER/VIB when s % 20 == 0/7/14, CTRL_STATUS when
 *   s % 100 == 3, CTRL_TELEM_SCHED when s % 100 == 33, CTRL_TELEM_TIMING when s % 100 == 53,
 *   CTRL_TELEM_RXERR when s % 100 == 83.
 */
#ifndef RIG_NODE_H
#define RIG_NODE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "ctrl.h"
#include "rig_e2e.h"
#include "rig_proto.h"

#define RIG_NODE_TICK          1             /**< rig_node_rx: this frame closed a plant tick */
#define RIG_NODE_ERR_DECODE    (-RIG_ERANGE) /**< rig_node_rx: passed E2E, out of DBC range */
#define RIG_NODE_ERR_RATE      (-RIG_EAGAIN) /**< rig_node_rx: host frame beyond the rate limit */
#define RIG_NODE_N_RX          10u           /**< receive channels (rig_node_rx_spec_len) */
#define RIG_NODE_CMD_QUEUE     4u            /**< host commands buffered between steps */
#define RIG_NODE_ESTOP_HOLD_US 300000u       /**< [us] e-stop stays asserted after the last frame */
#define RIG_NODE_SENSOR_TMO_US 5000u         /**< [us] PLANT_ENC_PROBE / PLANT_ACCEL timeout */
#define RIG_NODE_THERMO_TMO_US 50000u        /**< [us] PLANT_THERMO timeout */
#define RIG_NODE_HB_TMO_US     100000u       /**< [us] PLANT_STATUS timeout */

/** Board transmit hook. */
typedef struct {
    /** Queue one frame for sending; never blocks. Returns 0 or a negative code. */
    int (*tx)(void *user, uint32_t can_id, const uint8_t *data, uint8_t dlc);
    void *user;
} rig_node_io_t;

/** Index of each transmitted frame in rig_node_t.alive[]. */
enum {
    RIG_NODE_TX_MOTOR,
    RIG_NODE_TX_HEATER,
    RIG_NODE_TX_STATUS,
    RIG_NODE_TX_SPEED,
    RIG_NODE_TX_CHAMBER,
    RIG_NODE_TX_VIB,
    RIG_NODE_TX_TIMING,
    RIG_NODE_TX_RXERR,
    RIG_NODE_TX_SCHED,
    RIG_NODE_N_TX
};

typedef struct {
    ctrl_t ctrl;
    ctrl_inputs_t in;                      /**< inputs collected since the last step */
    ctrl_outputs_t out;                    /**< outputs of the last step */
    rig_e2e_rx_spec_t spec[RIG_NODE_N_RX]; /**< receive table (rig_node_rx_spec + timeouts) */
    rig_e2e_rx_t rx;
    rig_node_io_t io;
    bool lockstep;
    uint8_t alive[RIG_NODE_N_TX];
    rig_host_cmd_t cmdq[RIG_NODE_CMD_QUEUE];
    uint32_t cmdq_len;
    bool enc_have;
    uint32_t enc32; /**< [counts] extended encoder count */
    bool tick_have;
    uint16_t tick;       /**< [ms] last closing plant tick */
    uint32_t tick_ext;   /**< [ms] extended plant tick */
    uint8_t tick_phase;  /**< extended plant tick mod 100 (lockstep transmit schedule) */
    uint16_t accel_tick; /**< [ms] tick of the last accel frame (its wire has the low 8 bits) */
    bool estop_active;
    uint32_t estop_last_us;
    uint32_t sched;           /**< steps done */
    uint8_t sched_phase;      /**< steps done mod 100 (real-time transmit schedule) */
    rig_plant_status_t plant; /**< last plant status */
    uint32_t overruns;        /**< board timing, set by rig_node_set_timing */
    uint32_t jitter_max_us;
    uint32_t rxq_drops;
    uint32_t decode_errors;    /**< frames out of DBC range (grows) */
    uint32_t cmd_dropped;      /**< host commands lost to a full queue (grows) */
    uint32_t tick_mismatch;    /**< accel frame of another tick at the closing frame (grows) */
    uint32_t tx_fail;          /**< transmit hook errors (grows) */
    uint32_t tx_frames;        /**< frames handed to the hook (grows) */
    bool stop_pending;         /**< a STOP arrived: applied at the next step, before the queue */
    uint32_t cmd_superseded;   /**< queued commands dropped by a later STOP (grows) */
    uint32_t host_session;     /**< [-] Session of the last HOST_HEARTBEAT (0: none yet) */
    uint32_t session_changes;  /**< new host sessions seen (grows) */
    uint32_t host_session_old; /**< [-] the Session the last change replaced (0: none) */
    bool session_recent; /**< the last change replaced a live session, within the host timeout */
    uint32_t session_change_us;   /**< [us] host time of the last session change */
    bool session_conflict;        /**< a conflicting heartbeat within the host timeout */
    uint32_t session_conflict_us; /**< [us] host time of the last conflicting heartbeat */
    uint32_t session_conflicts;   /**< conflicting heartbeats refused (grows) */
    float cmd_tokens;             /**< [frames] rate-limit bucket level */
    uint32_t cmd_tokens_us;       /**< [us] time of the last refill */
    uint32_t cmd_rate_dropped;    /**< host frames refused by the rate limit (grows) */
    bool hb_have;                 /**< a heartbeat arrived within the host timeout */
    uint32_t hb_last_us;          /**< [us] host time of the last heartbeat */
    bool host_clock_set;          /**< the board gives the host's time (rig_node_set_host_clock) */
    uint32_t host_now_us;         /**< [us] the board's host clock, last value given */
} rig_node_t;

/** The node's default receive table (ID, timeout), for board kernel filters and tests. */
extern const rig_e2e_rx_spec_t rig_node_rx_spec[];
extern const size_t rig_node_rx_spec_len;

/** Initialise (cal NULL: the default calibration, and -RIG_EINVAL as for a bad one). Returns 0,
 * or -RIG_EINVAL on a bad calibration or io without tx. */
int rig_node_init(rig_node_t *n, const ctrl_calib_t *cal, const rig_node_io_t *io, bool lockstep);

/** One received frame. @retval RIG_NODE_TICK closing frame of a plant tick (lockstep: step
 * now) @retval 0 accepted @retval <0 rejected (RIG_E2E_ERR_* or RIG_NODE_ERR_DECODE). */
int rig_node_rx(rig_node_t *n, uint32_t can_id, const uint8_t *data, size_t dlc, uint32_t now_us);

/** One control period of dt_s ending at now_us: freshness, ctrl_step, transmit. */
void rig_node_step(rig_node_t *n, uint32_t now_us, float dt_s);

/** Send zero actuator commands (motor 0 V, drive off, heaters 0) now, e.g. before exit. */
void rig_node_send_safe(rig_node_t *n);

/** Board timing figures for CTRL_TELEM_TIMING (monotonic counters / maxima). */
void rig_node_set_timing(rig_node_t *n, uint32_t overruns, uint32_t jitter_max_us,
                         uint32_t rxq_drops);

/** A board's hard-wired e-stop input is asserted at now_us: the same as a HOST_ESTOP frame
 * with EStop=1 (held RIG_NODE_ESTOP_HOLD_US after the last call). */
void rig_node_estop_input(rig_node_t *n, uint32_t now_us);

/** The board's wall clock [us] for timing the host heartbeat: a lockstep board runs the node
 * on plant time, which can run faster or slower than the host's. Call before rig_node_rx /
 * rig_node_step; until the first call the node times the host on now_us. */
void rig_node_set_host_clock(rig_node_t *n, uint32_t now_us);

/** Bus-off reported by the CAN driver (raises CTRL_F_CAN_ERRORS while set). */
void rig_node_set_bus_off(rig_node_t *n, bool bus_off);

/**
 * Change the receive timeouts [us] (0 keeps a value): the 1 kHz sensor frames, the
 * thermocouple frame and the plant heartbeat. For boards whose scheduling jitter exceeds the
 * defaults (e.g. real-time mode inside an emulated VM). @retval 0 @retval -RIG_EINVAL a
 * timeout is >= 2^31 us or shorter than 2 ms.
 */
int rig_node_set_timeouts(rig_node_t *n, uint32_t sensor_us, uint32_t thermo_us, uint32_t hb_us);

/** Plant time of the last closing tick [us] (lockstep clock). */
static inline uint32_t rig_node_tick_time_us(const rig_node_t *n)
{
    return n->tick_ext * 1000u;
}

#endif /* RIG_NODE_H */
