/* rig_e2e - see rig_e2e.h for the contract. */
#include "rig_e2e.h"

static inline void inc_sat(uint32_t *c, uint32_t by)
{
    *c = (*c > UINT32_MAX - by) ? UINT32_MAX : *c + by;
}

static uint8_t crc8_update(uint8_t crc, uint8_t byte)
{
    crc = (uint8_t)(crc ^ byte);
    for (unsigned i = 0; i < 8u; ++i) {
        const bool top = (crc & 0x80u) != 0u;
        crc = (uint8_t)(crc << 1);
        if (top) {
            crc = (uint8_t)(crc ^ 0x1Du);
        }
    }
    return crc;
}

uint8_t rig_e2e_crc8(const uint8_t *data, size_t len)
{
    uint8_t crc = 0xFFu;
    for (size_t i = 0; i < len; ++i) {
        crc = crc8_update(crc, data[i]);
    }
    return (uint8_t)(crc ^ 0xFFu);
}

uint8_t rig_e2e_frame_crc(uint32_t can_id, const uint8_t *payload)
{
    uint8_t crc = 0xFFu;
    crc = crc8_update(crc, (uint8_t)(can_id & 0xFFu));
    crc = crc8_update(crc, (uint8_t)((can_id >> 8) & 0xFFu));
    for (size_t i = 1; i < RIG_E2E_DLC; ++i) {
        crc = crc8_update(crc, payload[i]);
    }
    return (uint8_t)(crc ^ 0xFFu);
}

void rig_e2e_protect(uint32_t can_id, uint8_t *payload, uint8_t *alive)
{
    payload[1] = (uint8_t)((payload[1] & 0xF0u) | (*alive & 0x0Fu));
    payload[0] = rig_e2e_frame_crc(can_id, payload);
    *alive = (uint8_t)((*alive + 1u) & 0x0Fu);
}

int rig_e2e_rx_init(rig_e2e_rx_t *rx, const rig_e2e_rx_spec_t *spec, size_t n)
{
    if (rx == NULL || spec == NULL || n == 0u || n > RIG_E2E_MAX_RX) {
        return RIG_E2E_ERR_ARG;
    }
    for (size_t i = 0; i < n; ++i) {
        if (spec[i].can_id > 0x7FFu || spec[i].timeout_us >= 0x80000000u) {
            return RIG_E2E_ERR_ARG;
        }
        for (size_t j = 0; j < i; ++j) {
            if (spec[j].can_id == spec[i].can_id) {
                return RIG_E2E_ERR_ARG;
            }
        }
    }
    rx->spec = spec;
    rx->n = n;
    for (size_t i = 0; i < RIG_E2E_MAX_RX; ++i) {
        rx->chan[i] = (rig_e2e_rx_chan_t){.stale = true};
    }
    rx->cnt = (rig_e2e_counters_t){0};
    return 0;
}

int rig_e2e_rx_find(const rig_e2e_rx_t *rx, uint32_t can_id)
{
    for (size_t i = 0; i < rx->n; ++i) {
        if (rx->spec[i].can_id == can_id) {
            return (int)i;
        }
    }
    return -1;
}

int rig_e2e_rx_accept(rig_e2e_rx_t *rx, uint32_t can_id, const uint8_t *data, size_t dlc,
                      uint32_t now_us)
{
    if (rx == NULL || (data == NULL && dlc > 0u)) {
        return RIG_E2E_ERR_ARG;
    }
    const int idx = rig_e2e_rx_find(rx, can_id);
    if (idx < 0) {
        inc_sat(&rx->cnt.unknown_id, 1u);
        return RIG_E2E_ERR_UNKNOWN;
    }
    if (dlc != RIG_E2E_DLC) {
        inc_sat(&rx->cnt.wrong_dlc, 1u);
        return RIG_E2E_ERR_DLC;
    }
    if (rig_e2e_frame_crc(can_id, data) != data[0]) {
        inc_sat(&rx->cnt.bad_crc, 1u);
        return RIG_E2E_ERR_CRC;
    }
    rig_e2e_rx_chan_t *ch = &rx->chan[idx];
    const uint8_t alive = rig_e2e_alive(data);
    if (ch->synced) {
        const uint8_t delta = (uint8_t)((alive - ch->last_alive) & 0x0Fu);
        if (delta == 0u) {
            inc_sat(&rx->cnt.repeated, 1u);
            return RIG_E2E_ERR_REPEAT;
        }
        if (delta > 1u) {
            inc_sat(&rx->cnt.skipped, 1u);
            inc_sat(&rx->cnt.lost, (uint32_t)delta - 1u);
        }
    }
    ch->last_alive = alive;
    ch->last_rx_us = now_us;
    ch->synced = true;
    ch->stale = false;
    inc_sat(&ch->accepted, 1u);
    inc_sat(&rx->cnt.accepted, 1u);
    return idx;
}

size_t rig_e2e_rx_poll(rig_e2e_rx_t *rx, uint32_t now_us)
{
    size_t n_stale = 0;
    for (size_t i = 0; i < rx->n; ++i) {
        rig_e2e_rx_chan_t *ch = &rx->chan[i];
        const uint32_t timeout = rx->spec[i].timeout_us;
        if (!ch->stale && timeout > 0u && (uint32_t)(now_us - ch->last_rx_us) > timeout) {
            ch->stale = true;
            ch->synced = false;
            inc_sat(&rx->cnt.stale, 1u);
        }
        if (ch->stale) {
            ++n_stale;
        }
    }
    return n_stale;
}

bool rig_e2e_rx_fresh(const rig_e2e_rx_t *rx, size_t idx)
{
    return idx < rx->n && !rx->chan[idx].stale;
}

void rig_e2e_rx_clear_counters(rig_e2e_rx_t *rx)
{
    rx->cnt = (rig_e2e_counters_t){0};
}

uint32_t rig_e2e_error_total(const rig_e2e_counters_t *c)
{
    uint32_t t = 0;
    inc_sat(&t, c->wrong_dlc);
    inc_sat(&t, c->bad_crc);
    inc_sat(&t, c->repeated);
    inc_sat(&t, c->skipped);
    inc_sat(&t, c->unknown_id);
    inc_sat(&t, c->stale);
    return t;
}
