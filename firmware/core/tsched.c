#include "tsched.h"

#include "ctrl_util.h"

#define MHZ_PER_HZ   1000.0f
#define CDEG_PER_DEG 100.0f

void tsched_init(tsched_t *s)
{
    *s = (tsched_t){0};
}

int tsched_cfg_check(const tsched_cfg_t *c)
{
    const bool ok = ctrl_finite(c->speed_max_hz) && c->speed_max_hz > 0.0f &&
                    c->speed_max_hz <= 65.535f && ctrl_finite(c->hyst_hz) && c->hyst_hz >= 0.0f &&
                    c->hyst_hz < 1.0f && ctrl_finite(c->sp_min_degc) &&
                    ctrl_finite(c->sp_max_degc) && c->sp_min_degc >= 0.0f &&
                    c->sp_min_degc < c->sp_max_degc && c->sp_max_degc <= 655.35f;
    return ok ? 0 : -RIG_EINVAL;
}

int tsched_errno(uint8_t reason)
{
    switch (reason) {
    case TSCHED_E_INDEX:
    case TSCHED_E_SPEED:
    case TSCHED_E_SETPOINT:
        return -RIG_ERANGE;
    case TSCHED_E_SEQUENCE:
        return -RIG_EPROTO;
    case TSCHED_E_INCOMPLETE:
        return -RIG_ENODATA;
    case TSCHED_E_NONFINITE:
        return -RIG_EDOM;
    case TSCHED_E_CHECKSUM:
    case TSCHED_E_DECODE:
        return -RIG_EBADMSG;
    case TSCHED_E_NO_TABLE:
        return -RIG_ENOENT;
    case TSCHED_E_OP:
        return -RIG_EOPNOTSUPP;
    default: /* TABLE, COUNT, FIRST, ORDER, FOLLOW */
        return -RIG_EINVAL;
    }
}

static int refuse_entry(tsched_t *s, int code)
{
    ctrl_inc(&s->entry_errors);
    s->last_error = (uint8_t)code;
    s->rejected_flag = true;
    s->st_open = false;
    return tsched_errno((uint8_t)code);
}

static int reject(tsched_t *s, int code)
{
    ctrl_inc(&s->rejected);
    s->last_error = (uint8_t)code;
    s->rejected_flag = true;
    s->st_open = false;
    return tsched_errno((uint8_t)code);
}

int tsched_entry(tsched_t *s, uint8_t table, uint8_t index, uint8_t count, float speed_hz,
                 float setpoint_degc)
{
    if (table >= TSCHED_N_TABLES) {
        return refuse_entry(s, TSCHED_E_TABLE);
    }
    if (count == 0u || count > TSCHED_MAX_ENTRIES) {
        return refuse_entry(s, TSCHED_E_COUNT);
    }
    if (index >= count) {
        return refuse_entry(s, TSCHED_E_INDEX);
    }
    if (index == 0u) {
        if (s->st_open) {
            ctrl_inc(&s->abandoned);
        }
        s->st_open = true;
        s->st_table = table;
        s->st_count = count;
        s->st_next = 0u;
    } else if (!s->st_open || table != s->st_table || count != s->st_count || index != s->st_next) {
        return refuse_entry(s, TSCHED_E_SEQUENCE);
    }
    s->st_speed_hz[index] = speed_hz; /* values are checked at commit */
    s->st_sp_degc[index] = setpoint_degc;
    s->st_next = (uint8_t)(index + 1u);
    return 0;
}

void tsched_bad_frame(tsched_t *s)
{
    (void)refuse_entry(s, TSCHED_E_DECODE);
}

uint16_t tsched_crc16(const uint8_t *data, size_t len)
{
    uint16_t crc = 0xFFFFu;
    for (size_t i = 0; i < len; ++i) {
        crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)data[i] << 8));
        for (int b = 0; b < 8; ++b) {
            const bool msb = (crc & 0x8000u) != 0u;
            crc = (uint16_t)(crc << 1);
            if (msb) {
                crc = (uint16_t)(crc ^ 0x1021u);
            }
        }
    }
    return crc;
}

uint16_t tsched_checksum(uint8_t table, uint8_t count, const uint16_t *speed_mhz,
                         const uint16_t *sp_cdegc)
{
    uint8_t buf[2u + 4u * TSCHED_MAX_ENTRIES];
    const uint8_t n = count > TSCHED_MAX_ENTRIES ? (uint8_t)TSCHED_MAX_ENTRIES : count;
    size_t k = 0;
    buf[k++] = table;
    buf[k++] = count;
    for (uint8_t i = 0; i < n; ++i) {
        buf[k++] = (uint8_t)(speed_mhz[i] & 0xFFu);
        buf[k++] = (uint8_t)(speed_mhz[i] >> 8);
        buf[k++] = (uint8_t)(sp_cdegc[i] & 0xFFu);
        buf[k++] = (uint8_t)(sp_cdegc[i] >> 8);
    }
    return tsched_crc16(buf, k);
}

static uint16_t quantise(float v, float per_unit)
{
    return (uint16_t)floorf(v * per_unit + 0.5f); /* v already range-checked, >= 0 */
}

int tsched_commit(tsched_t *s, const tsched_cfg_t *cfg, uint8_t table, uint8_t count,
                  uint16_t checksum)
{
    if (table >= TSCHED_N_TABLES) {
        return reject(s, TSCHED_E_TABLE);
    }
    if (!s->st_open || s->st_table != table) {
        return reject(s, TSCHED_E_SEQUENCE);
    }
    if (count != s->st_count) {
        return reject(s, TSCHED_E_COUNT);
    }
    if (s->st_next != count) {
        return reject(s, TSCHED_E_INCOMPLETE);
    }
    for (uint8_t i = 0; i < count; ++i) {
        if (!ctrl_finite(s->st_speed_hz[i]) || !ctrl_finite(s->st_sp_degc[i])) {
            return reject(s, TSCHED_E_NONFINITE);
        }
    }
    for (uint8_t i = 0; i < count; ++i) {
        if (s->st_speed_hz[i] < 0.0f || s->st_speed_hz[i] > cfg->speed_max_hz) {
            return reject(s, TSCHED_E_SPEED);
        }
    }
    for (uint8_t i = 0; i < count; ++i) {
        if (s->st_sp_degc[i] < cfg->sp_min_degc || s->st_sp_degc[i] > cfg->sp_max_degc) {
            return reject(s, TSCHED_E_SETPOINT);
        }
    }
    tsched_table_t t = {.n = count};
    for (uint8_t i = 0; i < count; ++i) {
        t.speed_mhz[i] = quantise(s->st_speed_hz[i], MHZ_PER_HZ);
        t.sp_cdegc[i] = quantise(s->st_sp_degc[i], CDEG_PER_DEG);
    }
    if (t.speed_mhz[0] != 0u) {
        return reject(s, TSCHED_E_FIRST);
    }
    for (uint8_t i = 1; i < count; ++i) {
        if (t.speed_mhz[i] <= t.speed_mhz[i - 1u]) {
            return reject(s, TSCHED_E_ORDER);
        }
    }
    if (tsched_checksum(table, count, t.speed_mhz, t.sp_cdegc) != checksum) {
        return reject(s, TSCHED_E_CHECKSUM);
    }
    s->tab[table] = t; /* the swap: the table in use changes in one step, never partially */
    s->st_open = false;
    s->rejected_flag = false;
    s->last_error = TSCHED_OK;
    if (table == s->active) {
        s->have_index = false;
    }
    ctrl_inc(&s->committed);
    return 0;
}

int tsched_on(tsched_t *s, bool follow_a, bool follow_b)
{
    if (s->tab[TSCHED_RAMP].n == 0u && s->tab[TSCHED_STEADY].n == 0u) {
        ctrl_inc(&s->rejected);
        s->last_error = TSCHED_E_NO_TABLE;
        s->rejected_flag = true;
        return tsched_errno(TSCHED_E_NO_TABLE);
    }
    if (!follow_a && !follow_b) {
        ctrl_inc(&s->rejected);
        s->last_error = TSCHED_E_FOLLOW;
        s->rejected_flag = true;
        return tsched_errno(TSCHED_E_FOLLOW);
    }
    if (!s->on) {
        s->have_index = false;
    }
    s->on = true;
    s->follow[0] = follow_a;
    s->follow[1] = follow_b;
    return 0;
}

void tsched_off(tsched_t *s)
{
    s->on = false;
    s->have_index = false;
}

void tsched_clear(tsched_t *s)
{
    tsched_off(s);
    s->tab[0].n = 0u;
    s->tab[1].n = 0u;
    s->st_open = false;
    s->follow[0] = s->follow[1] = false;
    s->rejected_flag = false;
    s->last_error = TSCHED_OK;
}

static float entry_hz(const tsched_table_t *t, uint8_t i)
{
    return (float)t->speed_mhz[i] * (1.0f / MHZ_PER_HZ);
}

/* Largest entry index whose speed is <= f (entry 0 is at 0 Hz). */
static uint8_t lookup(const tsched_table_t *t, float f)
{
    uint8_t j = 0u;
    for (uint8_t i = 1u; i < t->n && entry_hz(t, i) <= f; ++i) {
        j = i;
    }
    return j;
}

bool tsched_step(tsched_t *s, const tsched_cfg_t *cfg, float speed_hz, bool ramp_phase)
{
    if (!s->on) {
        return false;
    }
    uint8_t want = ramp_phase ? (uint8_t)TSCHED_RAMP : (uint8_t)TSCHED_STEADY;
    if (s->tab[want].n == 0u) {
        want = (uint8_t)(1u - want); /* only one table installed: it serves both phases */
    }
    const tsched_table_t *t = &s->tab[want];
    if (t->n == 0u) {
        tsched_off(s); /* unreachable through the API (ON needs a table); defensive */
        return false;
    }
    if (ctrl_finite(speed_hz)) {
        const float f = speed_hz < 0.0f ? -speed_hz : speed_hz;
        if (!s->have_index || want != s->active) {
            if (s->have_index) {
                ctrl_inc(&s->table_changes);
            }
            s->index = lookup(t, f);
        } else if (s->index + 1u < t->n && f >= entry_hz(t, (uint8_t)(s->index + 1u))) {
            s->index = lookup(t, f);
        } else if (s->index > 0u && f < entry_hz(t, s->index) - cfg->hyst_hz) {
            s->index = lookup(t, f + cfg->hyst_hz);
        }
        s->active = want;
        s->have_index = true;
    } else if (!s->have_index || want != s->active) {
        return s->have_index; /* no usable speed and no entry yet for this table: hold */
    }
    s->setpoint_degc = (float)t->sp_cdegc[s->index] * (1.0f / CDEG_PER_DEG);
    return true;
}
