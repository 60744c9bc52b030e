/* The probe and accelerometer readings of a sound rotor for the tests that simulate a shaft
 * without its lateral dynamics: at encoder count `count` (2000 counts/rev) the rotor whirls
 * once per revolution, 50 um at the probes (the run-out a real rotor shows; at rest it sits
 * there), the housing at 2 m/s^2. A turning rotor's readings so change every few samples, as
 * core/sensor_guard.h expects of them (a frozen reading at speed is a sensor fault). */
#ifndef WHIRL_H
#define WHIRL_H

#include <math.h>
#include <stdint.h>

typedef struct {
    float probe_x_m, probe_y_m;       /* [m] */
    float accel_x_m_s2, accel_y_m_s2; /* [m/s^2] */
} whirl_t;

static inline whirl_t whirl(uint32_t count)
{
    const float th = 6.28318531f * (float)(count % 2000u) / 2000.0f;
    const float c = cosf(th);
    const float s = sinf(th);
    return (whirl_t){.probe_x_m = 50e-6f * c,
                     .probe_y_m = 50e-6f * s,
                     .accel_x_m_s2 = -2.0f * c,
                     .accel_y_m_s2 = -2.0f * s};
}

#endif /* WHIRL_H */
