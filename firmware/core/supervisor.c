#include "supervisor.h"

#include "ctrl_util.h"

void supervisor_init(supervisor_t *s)
{
    *s = (supervisor_t){0};
    s->state = CTRL_STATE_BOOT;
}

static void go(supervisor_t *s, uint8_t state)
{
    if (s->state != state) {
        s->state = state;
        ctrl_inc(&s->transitions);
        if (state == CTRL_STATE_FAULT) {
            ctrl_inc(&s->fault_entries);
        }
    }
}

static void latch(supervisor_t *s, uint32_t causes, uint32_t mask)
{
    const uint32_t fresh = causes & ~(s->faults | s->warnings);
    for (unsigned i = 0; i < CTRL_F_WORD_BITS; ++i) {
        if (fresh & (UINT32_C(1) << i)) {
            ctrl_inc(&s->cause_count[i]);
        }
    }
    s->faults |= causes & mask;
    s->warnings |= causes & ~mask;
}

uint8_t supervisor_step(supervisor_t *s, const supervisor_in_t *in, uint32_t fault_mask)
{
    fault_mask |= CTRL_F_ESTOP; /* no mask disables the e-stop */
    /* CLEAR is evaluated against the causes present now, before they latch again. */
    if (in->request == CTRL_REQ_CLEAR_FAULTS) {
        if ((in->causes & fault_mask) != 0u) {
            ctrl_inc(&s->clear_refused);
        } else {
            s->faults = 0u;
            s->warnings = in->causes & ~fault_mask;
            if (s->state == CTRL_STATE_FAULT) {
                go(s, CTRL_STATE_IDLE);
            }
        }
    }
    latch(s, in->causes, fault_mask);
    if (s->faults != 0u) {
        const uint8_t st = s->state;
        const bool driven = st == CTRL_STATE_RUN || st == CTRL_STATE_HOLD || st == CTRL_STATE_STOP;
        if ((s->faults & ~CTRL_F_RAMP_STOP) == 0u && driven && !in->stopped) {
            go(s, CTRL_STATE_STOP); /* controlled ramp to stop, FAULT once at rest */
        } else {
            go(s, CTRL_STATE_FAULT);
        }
        if (in->request != CTRL_REQ_NONE && in->request != CTRL_REQ_CLEAR_FAULTS &&
            in->request != CTRL_REQ_SET_SPEED) {
            ctrl_inc(&s->req_ignored);
        }
        return s->state;
    }
    const uint8_t r = in->request;
    bool used = r == CTRL_REQ_NONE || r == CTRL_REQ_CLEAR_FAULTS || r == CTRL_REQ_SET_SPEED;
    switch (s->state) {
    case CTRL_STATE_BOOT:
        if (in->ready) {
            go(s, CTRL_STATE_IDLE);
        }
        break;
    case CTRL_STATE_IDLE:
        if (r == CTRL_REQ_RUN) {
            go(s, CTRL_STATE_RUN);
            used = true;
        }
        break;
    case CTRL_STATE_RUN:
        if (r == CTRL_REQ_HOLD) {
            go(s, CTRL_STATE_HOLD);
            used = true;
        } else if (r == CTRL_REQ_STOP) {
            go(s, CTRL_STATE_STOP);
            used = true;
        } else if (r == CTRL_REQ_RUN) {
            used = true; /* new target while running */
        }
        break;
    case CTRL_STATE_HOLD:
        if (r == CTRL_REQ_RUN) {
            go(s, CTRL_STATE_RUN);
            used = true;
        } else if (r == CTRL_REQ_STOP) {
            go(s, CTRL_STATE_STOP);
            used = true;
        } else if (r == CTRL_REQ_HOLD) {
            used = true;
        }
        break;
    case CTRL_STATE_STOP:
        if (r == CTRL_REQ_STOP) {
            used = true;
        }
        if (in->stopped) {
            go(s, CTRL_STATE_IDLE);
        }
        break;
    default: /* FAULT without faults cannot happen: a CLEAR took it to IDLE above */
        go(s, CTRL_STATE_IDLE);
        break;
    }
    if (!used) {
        ctrl_inc(&s->req_ignored);
    }
    return s->state;
}
