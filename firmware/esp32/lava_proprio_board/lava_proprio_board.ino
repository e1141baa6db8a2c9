/* lava_proprio_board: the ESP32 sketch of the sensor board (docs/hardware.md).
 *
 * Reads LP_N_SENSORS Bend Labs soft sensors over I2C with the SparkFun
 * Displacement Sensor library at LP_SAMPLE_HZ, and sends them over the UART in
 * the $LP line format (docs/serial-protocol.md); with LP_DEVICE_ENCODING it also
 * runs the muscle-spindle encoder every 1 ms and sends each step's spikes as a
 * $LS line. All of the protocol, schedule and encoder is the portable core in
 * firmware/core (the same code the host tests check against lava_proprio);
 * this file only binds it to the hardware:
 *   - a hardware timer (1 MHz, alarm every 1 ms) wakes the loop at each step;
 *   - at step n the loop takes, in lp_schedule's order, every sample due by
 *     n ms (one I2C read per sensor) and then encoder step n;
 *   - lines go to the UART's transmit buffer, or are dropped if it is full,
 *     so a too-slow baud rate shows as missing lines on the PC, never as a
 *     schedule that falls behind.
 * Timestamps are the scheduled times on the board's clock (micros() at start
 * plus the schedule's offset); the I2C read happens within 1 ms after it.
 * Built for arduino-esp32 core 3.x (timerBegin(frequency) API).
 */
#include <Arduino.h>
#include <Wire.h>

#include "SparkFun_Displacement_Sensor_Arduino_Library.h"
#include "lp_board_config.h"

extern "C" {
#include "lp_protocol.h"
#include "lp_schedule.h"
#include "lp_spindle.h"
}

static ADS sensors[LP_N_SENSORS];
static const uint8_t addresses[LP_N_SENSORS] = LP_SENSOR_ADDRESSES;
static float reading[LP_N_SENSORS];
static lp_schedule_t schedule;
static lp_spindle_t encoder;
static bool encoder_started = false;
static uint32_t t0_us;
static hw_timer_t *timer = nullptr;
static volatile uint32_t ticks = 0;   /* 1 ms ticks since the start (written by the ISR) */
static uint32_t dropped = 0;          /* lines the UART had no room for */

static void IRAM_ATTR on_tick()
{
    ticks = ticks + 1;
}

static void send(const char *line, size_t n)
{
    if ((size_t)Serial.availableForWrite() < n) {
        dropped++;
        return;
    }
    Serial.write((const uint8_t *)line, n);
}

static void read_sensors()
{
    for (int i = 0; i < LP_N_SENSORS; ++i) {
        if (sensors[i].available()) {   /* else hold the sensor's last value */
#if LP_READ_STRETCH
            reading[i] = sensors[i].getStretchingData();
#else
            reading[i] = sensors[i].getX();
#endif
        }
    }
}

void setup()
{
    Serial.setTxBufferSize(LP_TX_BUFFER);
    Serial.begin(LP_BAUD);
    Wire.begin(LP_I2C_SDA, LP_I2C_SCL, LP_I2C_HZ);
    for (int i = 0; i < LP_N_SENSORS; ++i) {
        while (!sensors[i].begin(addresses[i], Wire)) {
            /* not a $ line: the PC counts it as garbage and names it if nothing else comes */
            Serial.printf("no sensor at I2C 0x%02X (sensor %d); check wiring and pull-ups\r\n",
                          addresses[i], i);
            delay(1000);
        }
#if LP_READ_STRETCH
        sensors[i].enableStretching(true);
#endif
        sensors[i].setSampleRate(ADS_500_HZ);
        sensors[i].run();
    }
#if LP_DEVICE_ENCODING
    static const float cal[LP_N_SENSORS][2] = LP_CALIBRATION;
    float gd[LP_N_SENSORS], gs[LP_N_SENSORS];
    for (int i = 0; i < LP_N_SENSORS; ++i) {
        gd[i] = LP_GAMMA_DYNAMIC;
        gs[i] = LP_GAMMA_STATIC;
    }
    lp_spindle_params_t params;
    lp_spindle_default_params(&params);
    if (lp_spindle_init(&encoder, &params, LP_N_SENSORS, cal, gd, gs) != 0) {
        for (;;) {
            Serial.println("LP_CALIBRATION: every max must be above its min");
            delay(1000);
        }
    }
#endif
    lp_schedule_init(&schedule, LP_SAMPLE_HZ, LP_DEVICE_ENCODING);
    timer = timerBegin(1000000);              /* 1 MHz: the counter is in microseconds */
    timerAttachInterrupt(timer, &on_tick);
    timerAlarm(timer, 1000, true, 0);         /* every 1 ms, for ever */
    t0_us = micros();
}

void loop()
{
    static uint32_t done = 0;                 /* ticks handled */
    static char line[LP_LINE_MAX];
    static float ia[LP_N_SENSORS], ii[LP_N_SENSORS];
    uint32_t now = ticks;
    if (now == done)
        return;
    done = now;
    /* everything due by `now` ms, in time order (a sample before a step at the same time) */
    for (;;) {
        lp_event_t e = lp_schedule_peek(&schedule);
        if (e.time_us > (uint64_t)now * 1000u)
            break;
        lp_schedule_pop(&schedule);
        uint32_t stamp = t0_us + (uint32_t)e.time_us;
        size_t n;
        if (e.kind == LP_EVENT_SAMPLE) {
            read_sensors();
            n = lp_format_readings(line, sizeof line, stamp, reading, LP_N_SENSORS, 3);
#if LP_DEVICE_ENCODING
            if (!encoder_started) {   /* steady state of the first sample, generator (seed, 0) */
                lp_spindle_reset(&encoder, reading, LP_SEED, 0);
                encoder_started = true;
            }
#endif
        } else {
            lp_spindle_step(&encoder, reading, ia, ii);
            n = lp_format_spikes(line, sizeof line, stamp, lp_spindle_spikes(&encoder, ia, ii),
                                 LP_N_SENSORS);
        }
        send(line, n);
    }
}
