/* The controller node driven like a board: the plant's frames of each tick (lockstep), the
 * host's 10 Hz heartbeat, a transmit log. Shared by the node tests (test_fw_node.c,
 * test_fw_cmdpath.c); header-only, every function static. */
#ifndef NODE_FIXTURE_H
#define NODE_FIXTURE_H

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "rig_node.h"
#include "whirl.h"

#define MAX_TX 64

typedef struct {
    uint32_t id[MAX_TX];
    uint8_t data[MAX_TX][8];
    int n;
    int fail; /* make the hook fail */
} txlog_t;

static int tx_hook(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    txlog_t *t = user;
    if (t->fail || dlc != 8u) {
        return -1;
    }
    if (t->n < MAX_TX) {
        t->id[t->n] = id;
        memcpy(t->data[t->n], data, 8);
        ++t->n;
    }
    return 0;
}

typedef struct {
    rig_node_t node;
    txlog_t tx;
    uint8_t al_enc, al_acc, al_th, al_st, al_cmd, al_es, al_se, al_sc, al_hb;
    uint16_t tick;
    uint32_t enc_step; /* [counts] encoder advance per tick (7: 3.5 Hz) */
    uint32_t enc;      /* [counts] encoder count */
    bool host_silent;  /* no HOST_HEARTBEAT from the fixture's host */
    uint32_t now_ms;   /* [ms] plant time of the last tick (the node's extended clock) */
    uint32_t hb_ms;    /* [ms] plant time of the last heartbeat sent */
} fix_t;

/* the plant's frames of one tick, then (lockstep) the step they trigger */
static void plant_tick(fix_t *f)
{
    uint8_t b[8];
    /* plant time on the node's extended clock (continues across the 16-bit tick wrap) */
    const rig_node_t *n = &f->node;
    const uint32_t t_ms =
        n->tick_have ? n->tick_ext + (uint32_t)rig_tick_diff(f->tick, n->tick) : f->tick;
    const uint32_t now = t_ms * 1000u;
    f->now_ms = t_ms;
    if (f->tick % 10 == 0) {
        const rig_thermo_t th = {.tick = f->tick,
                                 .temp_a_degc = 25.0f + 0.01f * (float)(f->tick % 20 / 10),
                                 .temp_b_degc = 25.0f + 0.01f * (float)(f->tick % 20 / 10)};
        rig_pack_thermo(&th, &f->al_th, b);
        TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f->node, RIG_ID_PLANT_THERMO, b, 8, now));
    }
    if (f->tick % 100 == 50 && !f->host_silent) { /* the host's heartbeat (10 Hz) */
        const rig_host_heartbeat_t hb = {.session = 0x5EE5u};
        rig_pack_host_heartbeat(&hb, &f->al_hb, b);
        f->hb_ms = t_ms;
        TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f->node, RIG_ID_HOST_HEARTBEAT, b, 8, now));
    }
    if (f->tick % 10 == 5) {
        const rig_plant_status_t st = {.tick = f->tick};
        rig_pack_plant_status(&st, &f->al_st, b);
        TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f->node, RIG_ID_PLANT_STATUS, b, 8, now));
    }
    /* the armature current a sound motor draws at this speed for the last output, so the
     * motor guard's back-EMF speed agrees with the encoder: i = (V - ke w) / R */
    const float w_rad_s = 6.28318531f * 0.5f * (float)f->enc_step; /* 2000 counts/rev */
    const float v_V = n->out.drive_enable ? n->out.motor_voltage_V : 0.0f;
    const float i_A = n->out.drive_enable
                          ? (v_V - n->ctrl.cal.motor_ke_V_s_rad * w_rad_s) / n->ctrl.cal.motor_R_ohm
                          : 0.0f;
    const whirl_t wh = whirl(f->enc + f->enc_step); /* the rotor's sensors (whirl.h) */
    const rig_accel_t ac = {.tick = f->tick,
                            .accel_x_m_s2 = wh.accel_x_m_s2,
                            .accel_y_m_s2 = wh.accel_y_m_s2,
                            .motor_current_A = i_A};
    rig_pack_accel(&ac, &f->al_acc, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f->node, RIG_ID_PLANT_ACCEL, b, 8, now));
    f->enc += f->enc_step;
    const rig_enc_probe_t ep = {.encoder_low = (uint16_t)(f->enc & 0xFFFu),
                                .tick = f->tick,
                                .probe_x_m = wh.probe_x_m,
                                .probe_y_m = wh.probe_y_m};
    rig_pack_enc_probe(&ep, &f->al_enc, b);
    TEST_ASSERT_EQUAL_INT64(RIG_NODE_TICK,
                            rig_node_rx(&f->node, RIG_ID_PLANT_ENC_PROBE, b, 8, now));
    f->tx.n = 0;
    rig_node_step(&f->node, rig_node_tick_time_us(&f->node), 0.001f);
    ++f->tick;
}

/* cal NULL: the defaults (rig_node_init then returns -RIG_EINVAL, as documented) */
static void fix_init_cal(fix_t *f, const ctrl_calib_t *cal, bool lockstep)
{
    memset(f, 0, sizeof *f);
    const rig_node_io_t io = {.tx = tx_hook, .user = &f->tx};
    TEST_ASSERT_EQUAL_INT64(cal == NULL ? -RIG_EINVAL : 0,
                            rig_node_init(&f->node, cal, &io, lockstep));
    f->tick = 65000u; /* the tick wraps during the tests */
    f->enc_step = 7u;
}

static void fix_init(fix_t *f, bool lockstep)
{
    fix_init_cal(f, NULL, lockstep);
}

#endif /* NODE_FIXTURE_H */
