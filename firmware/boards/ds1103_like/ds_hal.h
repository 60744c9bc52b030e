/*
 * ds_hal - the hardware a DS1103-like real-time board offers the rig controller.
 *
 * A DS1103-class board (the paper's controller ran on a dSPACE DS1103: a PowerPC 750 with a
 * real-time timer, ADC/DAC channels, incremental-encoder interfaces, digital I/O, a CAN
 * controller and dual-port memory the host PC reads and writes while the board runs) is
 * ported by implementing these functions for its vendor library; ds_board.c (the glue) is
 * the only caller. None of them may block. All of them are called from the 1 kHz task
 * (interrupt context), never concurrently with each other.
 *
 * Channels and bit positions below are the glue's names; the port maps them to its pins.
 * Units: volts at the board's connectors, cycles of the cycle timer.
 */
#ifndef DS_HAL_H
#define DS_HAL_H

#include <stdbool.h>
#include <stdint.h>

/** Width of the incremental-encoder counter [bits] (the DS1103's is 24); ds_board extends it
 * to the 32-bit count the controller expects (at most 2^23 counts per period). */
#define DS_HAL_ENCODER_BITS 24u

/** ADC inputs [V]. */
typedef enum {
    DS_ADC_PROBE_X, /**< eddy-current probe X (rotor tilt alpha) */
    DS_ADC_PROBE_Y, /**< eddy-current probe Y (tilt beta) */
    DS_ADC_ACCEL_X, /**< housing accelerometer X (plausibility checked) */
    DS_ADC_ACCEL_Y, /**< housing accelerometer Y */
    DS_ADC_TC_A,    /**< thermocouple amplifier, chamber A */
    DS_ADC_TC_B,    /**< thermocouple amplifier, chamber B */
    DS_ADC_N
} ds_adc_ch_t;

/** PWM outputs (duty 0..1). */
typedef enum { DS_PWM_HEATER_A, DS_PWM_HEATER_B, DS_PWM_N } ds_pwm_ch_t;

/** Digital inputs (bits of ds_hal_din_read). */
#define DS_DIN_ESTOP    (1u << 0) /**< hard-wired e-stop loop open (asserted) */
#define DS_DIN_TC_A_BAD (1u << 1) /**< thermocouple amplifier A reports an open sensor */
#define DS_DIN_TC_B_BAD (1u << 2) /**< thermocouple amplifier B reports an open sensor */

/** Digital outputs (bits of ds_hal_dout_write). */
#define DS_DOUT_DRIVE_ENABLE (1u << 0) /**< motor power amplifier enabled */

/** One classic CAN frame of the board's CAN mailbox. */
typedef struct {
    uint32_t id; /**< 11-bit identifier */
    uint8_t dlc;
    uint8_t data[8];
} ds_can_frame_t;

/** Start the 1 kHz timer interrupt; its handler calls ds_board_tick() or ds_board_can_tick().
 * @return 0 or a negative errno-style code. */
int ds_hal_timer_start_1khz(void);

/** The free-running 32-bit cycle timer (e.g. the PowerPC time base, lower word) [cycles]. */
uint32_t ds_hal_cycles(void);

/** Cycle-timer frequency [Hz] (constant; a multiple of 1 MHz). */
uint32_t ds_hal_cycles_hz(void);

/** The encoder counter: DS_HAL_ENCODER_BITS wide, wraps freely [counts]. */
uint32_t ds_hal_encoder_read(void);

/** One ADC conversion [V]. @return 0, or a negative code (conversion failed; *v_V untouched). */
int ds_hal_adc_read(ds_adc_ch_t ch, float *v_V);

/** Motor voltage command to the power amplifier input [V] (the port clamps to its range). */
void ds_hal_dac_write_motor(float v_V);

/** Heater PWM duty [-] 0..1. */
void ds_hal_pwm_write(ds_pwm_ch_t ch, float duty);

/** Digital inputs, DS_DIN_* bits. */
uint32_t ds_hal_din_read(void);

/** Digital outputs, DS_DOUT_* bits. */
void ds_hal_dout_write(uint32_t bits);

/** Re-arm the watchdog (it resets the board when the task stops calling this). */
void ds_hal_watchdog_kick(void);

/** Queue one frame in the CAN transmit mailbox. @return 0 or a negative code when full. */
int ds_hal_can_send(const ds_can_frame_t *f);

/** Take the oldest frame of the CAN receive mailbox. @return true if *f was filled. */
bool ds_hal_can_receive(ds_can_frame_t *f);

/** Frames the CAN controller dropped because its receive mailbox was full (grows). */
uint32_t ds_hal_can_rx_overruns(void);

/** The CAN controller is bus-off. */
bool ds_hal_can_bus_off(void);

#endif /* DS_HAL_H */
