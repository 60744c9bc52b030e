/*
 * rig_e2e - end-to-end protection of the rig's cyclic CAN frames.
 *
 * Every frame of firmware/rig.dbc is 8 bytes long and carries, in the same place:
 *   byte 0        CRC-8 (SAE J1850: polynomial 0x1D, init 0xFF, final XOR 0xFF, no reflection)
 *   byte 1 [3:0]  4-bit alive counter, +1 per frame sent on that CAN ID, 15 wraps to 0
 * The CRC covers, in this order: the CAN ID as two bytes, low byte first (the "data ID", so a
 * payload sent under the wrong ID fails), then payload bytes 1..7. Check value: the CRC of the
 * nine ASCII bytes "123456789" with this algorithm (no data ID) is 0x4B.
 *
 * Receiver rules (rig_e2e_rx_accept):
 *   - CAN ID not in the receiver's table     -> rejected, counted unknown_id
 *   - DLC != 8                               -> rejected, counted wrong_dlc
 *   - CRC mismatch                           -> rejected, counted bad_crc
 *   - counter equal to the last accepted one -> rejected, counted repeated
 *   - counter advanced by 2..15              -> ACCEPTED, counted skipped (+ lost += delta - 1)
 *     on a channel with the default rule (the cyclic frames: a lost sample is replaced by
 *     the next); REJECTED on a strict channel (rig_e2e_rx_set_strict; the host's event
 *     frames, where an older frame replayed would be an old command), counted out_of_seq,
 *     and the counter is taken over, so after a real loss the next frame in sequence is
 *     accepted again
 *   - counter advanced by 1                  -> accepted
 *   - first frame on a channel, or first frame after the channel went stale or was
 *     resynchronised (rig_e2e_rx_resync): accepted with any counter (not counted as skipped).
 *     A channel with timeout 0 never goes stale, so only rig_e2e_rx_resync (the host's new
 *     session) resynchronises it.
 *   - a channel with no accepted frame for longer than its timeout is stale; each fresh->stale
 *     transition is counted once (rig_e2e_rx_poll).
 * rig_e2e_rx_accept_any applies the ID, DLC and CRC rules only (any counter accepted, the
 * channel synchronised to it): for the frames that must win whatever the counters hold, a
 * stop and an e-stop.
 * All counters are uint32_t that only grow (they saturate at UINT32_MAX); only
 * rig_e2e_rx_clear_counters() resets them.
 *
 * Time is injected: every call that needs time takes now_us from the caller (a free-running
 * microsecond clock, wrapping at 2^32; differences are computed modulo 2^32, so timeouts must
 * be < 2^31 us). No allocation, no OS header; all state lives in caller-owned structs.
 */
#ifndef RIG_E2E_H
#define RIG_E2E_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "rig_errno.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Payload length of every rig frame [bytes]. */
#define RIG_E2E_DLC 8u
/** Most receive channels one rig_e2e_rx_t can hold. */
#define RIG_E2E_MAX_RX 16u

/** Return codes of rig_e2e_rx_accept (negative errno values, rig_errno.h: frame rejected). */
#define RIG_E2E_ERR_DLC     (-RIG_EMSGSIZE) /**< DLC is not RIG_E2E_DLC */
#define RIG_E2E_ERR_UNKNOWN (-RIG_ENOENT)   /**< CAN ID not in the receive table */
#define RIG_E2E_ERR_CRC     (-RIG_EBADMSG)  /**< CRC-8 mismatch */
#define RIG_E2E_ERR_REPEAT  (-RIG_EALREADY) /**< alive counter repeated (duplicate/frozen) */
#define RIG_E2E_ERR_ARG     (-RIG_EINVAL)   /**< NULL pointer or bad table (programming error) */
#define RIG_E2E_ERR_SEQ     (-RIG_EPROTO)   /**< counter jumped on a strict channel */

/** CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF) of len bytes. */
uint8_t rig_e2e_crc8(const uint8_t *data, size_t len);

/** The frame CRC: crc8 over {id & 0xFF, id >> 8, payload[1..7]}. payload must hold 8 bytes. */
uint8_t rig_e2e_frame_crc(uint32_t can_id, const uint8_t *payload);

/**
 * Protect a packed 8-byte payload in place before sending: writes *alive (0..15) into the low
 * nibble of byte 1 (keeping its high nibble), then the CRC into byte 0, then advances *alive
 * modulo 16. One alive counter per transmitted CAN ID, owned by the caller.
 */
void rig_e2e_protect(uint32_t can_id, uint8_t *payload, uint8_t *alive);

/** The alive counter of a payload (low nibble of byte 1). */
static inline uint8_t rig_e2e_alive(const uint8_t *payload)
{
    return (uint8_t)(payload[1] & 0x0Fu);
}

/** One entry of a receiver's table: which CAN ID it accepts and when it goes stale. */
typedef struct {
    uint32_t can_id;     /**< 11-bit CAN ID */
    uint32_t timeout_us; /**< [us] stale after this long without an accepted frame; 0 = never */
} rig_e2e_rx_spec_t;

/** Per-channel receive state (internal; read with the accessors). */
typedef struct {
    uint32_t last_rx_us; /**< [us] time of the last accepted frame */
    uint32_t accepted;   /**< frames accepted on this channel */
    uint8_t last_alive;  /**< alive counter of the last accepted frame */
    bool synced;         /**< a frame was accepted and the channel is not stale */
    bool stale;          /**< the channel went stale (or never received) */
} rig_e2e_rx_chan_t;

/** Receive error counters; they only grow. */
typedef struct {
    uint32_t accepted;   /**< frames accepted */
    uint32_t wrong_dlc;  /**< frames with DLC != 8 */
    uint32_t bad_crc;    /**< frames with a CRC mismatch */
    uint32_t repeated;   /**< frames with a repeated alive counter */
    uint32_t skipped;    /**< accepted frames whose counter skipped one or more values */
    uint32_t lost;       /**< sum of skipped counter values (estimated lost frames) */
    uint32_t unknown_id; /**< frames with an ID outside the table */
    uint32_t out_of_seq; /**< frames refused for a counter jump on a strict channel */
    uint32_t stale;      /**< fresh -> stale transitions over all channels */
} rig_e2e_counters_t;

/** A receiver: its table (borrowed, must outlive it), channel states and counters. */
typedef struct {
    const rig_e2e_rx_spec_t *spec;
    size_t n;
    rig_e2e_rx_chan_t chan[RIG_E2E_MAX_RX];
    rig_e2e_counters_t cnt;
    uint32_t strict; /**< bit i set: channel i follows the strict counter rule */
} rig_e2e_rx_t;

/**
 * Set up a receiver for n channels (n <= RIG_E2E_MAX_RX, IDs unique). All channels start stale
 * (never received). @retval 0 ok  @retval RIG_E2E_ERR_ARG bad table
 */
int rig_e2e_rx_init(rig_e2e_rx_t *rx, const rig_e2e_rx_spec_t *spec, size_t n);

/**
 * Validate one received frame at time now_us.
 * @retval >=0 accepted: the index of its channel in the table
 * @retval RIG_E2E_ERR_DLC / _UNKNOWN / _CRC / _REPEAT rejected (and counted)
 * @retval RIG_E2E_ERR_ARG NULL pointer (not counted)
 * A rejected frame never changes the channel's freshness, nor its alive state except on a
 * strict channel's counter jump (RIG_E2E_ERR_SEQ: the counter is taken over).
 */
int rig_e2e_rx_accept(rig_e2e_rx_t *rx, uint32_t can_id, const uint8_t *data, size_t dlc,
                      uint32_t now_us);

/** rig_e2e_rx_accept without the counter rules: any alive counter is accepted (and taken
 * over). Same return values except RIG_E2E_ERR_REPEAT / _SEQ, which it never returns. */
int rig_e2e_rx_accept_any(rig_e2e_rx_t *rx, uint32_t can_id, const uint8_t *data, size_t dlc,
                          uint32_t now_us);

/** Give channel idx the strict counter rule (a jump is refused). Call after rig_e2e_rx_init. */
void rig_e2e_rx_set_strict(rig_e2e_rx_t *rx, size_t idx);

/** Resynchronise channel idx: its next frame is accepted with any counter (e.g. the sender
 * restarted). Freshness is kept. */
void rig_e2e_rx_resync(rig_e2e_rx_t *rx, size_t idx);

/** Cancel a pending resynchronisation of channel idx: it is held to the counter of its last
 * accepted frame again (a channel that never accepted a frame stays as it is). */
void rig_e2e_rx_unresync(rig_e2e_rx_t *rx, size_t idx);

/** Mark channels stale whose timeout passed at now_us; counts each new stale once. Call once
 * per control step. @return number of channels that are stale now (incl. never received). */
size_t rig_e2e_rx_poll(rig_e2e_rx_t *rx, uint32_t now_us);

/** True when channel idx has accepted a frame and has not gone stale. */
bool rig_e2e_rx_fresh(const rig_e2e_rx_t *rx, size_t idx);

/** Index of can_id in the table, or -RIG_ENOENT. */
int rig_e2e_rx_find(const rig_e2e_rx_t *rx, uint32_t can_id);

/** Channel idx's age at now_us: since its last accepted frame [us], what its timeout judges;
 * false (and *age_us untouched) before it accepted one. */
static inline bool rig_e2e_rx_age_us(const rig_e2e_rx_t *rx, size_t idx, uint32_t now_us,
                                     uint32_t *age_us)
{
    if (rx->chan[idx].accepted == 0u) {
        return false;
    }
    *age_us = now_us - rx->chan[idx].last_rx_us;
    return true;
}

/** Zero the counters (explicit clear only); channel states are kept. */
void rig_e2e_rx_clear_counters(rig_e2e_rx_t *rx);

/** Total of all error counters (wrong_dlc + bad_crc + repeated + skipped + unknown_id +
 * out_of_seq + stale), saturating. */
uint32_t rig_e2e_error_total(const rig_e2e_counters_t *cnt);

/** Saturate a 32-bit counter to 8 bits for the CAN status frames. */
static inline uint8_t rig_e2e_sat8(uint32_t v)
{
    return (v > 255u) ? (uint8_t)255u : (uint8_t)v;
}

/** Saturate a 32-bit counter to 16 bits for the CAN status frames. */
static inline uint16_t rig_e2e_sat16(uint32_t v)
{
    return (v > 65535u) ? (uint16_t)65535u : (uint16_t)v;
}

#ifdef __cplusplus
}
#endif
#endif /* RIG_E2E_H */
