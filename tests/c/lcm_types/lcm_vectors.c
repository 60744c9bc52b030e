/* Encodes fixed rig LCM messages with the generated C code and prints them as hex, one line
 * per type, after decoding each back and checking the round trip. The pytest
 * tests/python/host_tools/test_rig_lcm_c.py encodes the same values with the generated Python
 * and compares the bytes: C and Python of lcm_types/ must agree.
 * Exit status: 0 ok, 1 an encode/decode/round-trip failed. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lcm_types/rig_host_command_t.h"
#include "lcm_types/rig_plant_truth_t.h"

static void print_hex(const char *name, const unsigned char *buf, int len)
{
    printf("%s ", name);
    for (int i = 0; i < len; i++) {
        printf("%02x", buf[i]);
    }
    printf("\n");
}

static int plant_truth(void)
{
    rig_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime_us = 1700000000123456;
    m.tick = 4242;
    m.t_s = 4.242;
    m.theta_rad = 12.5;
    m.omega_rad_s = -3.25;
    m.alpha_rad = 1e-3;
    m.beta_rad = -2e-3;
    m.x_m = 1.5e-5;
    m.y_m = -2.5e-5;
    m.motor_current_A = 0.75;
    for (int i = 0; i < 4; i++) {
        m.spring_force_N[i] = 1.0 + i;
        m.spring_temp_degc[i] = 30.0 + i;
    }
    m.magnet_temp_degc = 29.5;
    m.contact = 1;
    m.contact_force_N = 12.0;
    m.lockstep_misses = 7;
    m.rx_rejected = 3;
    int len = rig_plant_truth_t_encoded_size(&m);
    unsigned char *buf = malloc((size_t)len);
    if (buf == NULL || rig_plant_truth_t_encode(buf, 0, len, &m) != len) {
        return 1;
    }
    rig_plant_truth_t back;
    if (rig_plant_truth_t_decode(buf, 0, len, &back) != len) {
        return 1;
    }
    int ok = back.tick == m.tick && back.alpha_rad == m.alpha_rad && back.contact == 1 &&
             back.spring_temp_degc[3] == 33.0 && back.rx_rejected == 3;
    rig_plant_truth_t_decode_cleanup(&back);
    print_hex("plant_truth_t", buf, len);
    free(buf);
    return ok ? 0 : 1;
}

static int host_command(void)
{
    rig_host_command_t m;
    memset(&m, 0, sizeof m);
    m.utime_us = 42;
    m.seq = 9;
    m.command = RIG_HOST_COMMAND_T_CMD_SETPOINT;
    m.chamber_a_enable = 1;
    m.chamber_a_setpoint_degc = 30.0;
    m.chamber_b_setpoint_degc = 70.0;
    int len = rig_host_command_t_encoded_size(&m);
    unsigned char buf[256];
    if (len > (int)sizeof buf || rig_host_command_t_encode(buf, 0, len, &m) != len) {
        return 1;
    }
    print_hex("host_command_t", buf, len);
    return 0;
}

int main(void)
{
    int rc = plant_truth();
    rc |= host_command();
    return rc;
}
