//! Expected bytes on the wire, computed from the datasheets (not from the crate's maths).

use embedded_hal_mock::eh1::i2c::Transaction as T;

/// PCA9685, 25 MHz internal oscillator, 50 Hz: PRE_SCALE = round(25e6 / (4096 * 50)) - 1.
pub const PRESCALE_50HZ: u8 = 121;
/// One counter tick, microseconds: (PRE_SCALE + 1) / 25 MHz.
pub const TICK_US: f64 = (PRESCALE_50HZ as f64 + 1.0) / 25.0;

/// LEDn_ON_L register of channel n (datasheet table 4: 0x06 + 4n).
fn led_on_l(ch: u8) -> u8 {
    0x06 + 4 * ch
}

/// Init: PRE_SCALE while asleep, MODE1 = ALLCALL (wake), MODE1 |= AI on the first
/// auto-incremented write, then LEDn_OFF_H bit 4 (full off) for every channel.
pub fn pca_init(addr: u8, channels: &[u8]) -> Vec<T> {
    let mut v = vec![
        T::write(addr, vec![0xFE, PRESCALE_50HZ]),
        T::write(addr, vec![0x00, 0x01]),
        T::write(addr, vec![0x00, 0x21]),
    ];
    v.extend(channels.iter().map(|&ch| pca_off(addr, ch)));
    v
}

/// A pulse of `us` on `ch`: ON = 0, OFF = round(us / tick).
pub fn pca_pulse(addr: u8, ch: u8, us: f64) -> T {
    let off = (us / TICK_US).round() as u16;
    T::write(addr, vec![led_on_l(ch), 0, 0, off as u8, (off >> 8) as u8])
}

/// Full off on `ch`: LEDn_OFF_L = 0, LEDn_OFF_H = 0x10.
pub fn pca_off(addr: u8, ch: u8) -> T {
    T::write(addr, vec![led_on_l(ch) + 2, 0x00, 0x10])
}

/// Servo pulse: 1000..2000 us over -travel..travel of the trimmed, signed angle.
pub fn servo_us(angle: f64, sign: f64, trim: f64, travel: f64) -> f64 {
    (1500.0 + sign * (angle + trim) / travel * 500.0).clamp(1000.0, 2000.0)
}

/// INA219 calibration register (datasheet eq. 1): trunc(0.04096 / (LSB * R)), bit 0 clear.
pub fn ina_cal(lsb_a: f64, shunt_ohm: f64) -> u16 {
    ((0.04096 / (lsb_a * shunt_ohm)).trunc() as u16) & !1
}

/// Reset (CONFIG = 0x399F | RST), read back the default 0x399F, write CALIBRATION.
pub fn ina_init(addr: u8, cal: u16) -> Vec<T> {
    vec![
        T::write(addr, vec![0x00, 0xB9, 0x9F]),
        T::write_read(addr, vec![0x00], vec![0x39, 0x9F]),
        T::write(addr, vec![0x05, (cal >> 8) as u8, cal as u8]),
    ]
}

/// Registers the chip would hold for `v` volts and `i` amperes: BUS = (V / 4 mV) << 3 |
/// CNVR; CURRENT = I / LSB; POWER = CURRENT * BUS_4mV / 5000 (datasheet 8.5.1).
pub fn ina_read(addr: u8, v: f64, i: f64, lsb_a: f64, overflow: bool) -> Vec<T> {
    let bus4 = (v * 1000.0 / 4.0).round() as u16;
    let bus = (bus4 << 3) | 0b10 | u16::from(overflow);
    let cur = (i / lsb_a).round() as i16;
    let pow = (i32::from(cur).unsigned_abs() * u32::from(bus4) / 5000) as u16;
    let be = |x: u16| vec![(x >> 8) as u8, x as u8];
    let mut t = vec![T::write_read(addr, vec![0x02], be(bus))];
    if !overflow {
        t.push(T::write_read(addr, vec![0x04], be(cur as u16)));
        t.push(T::write_read(addr, vec![0x03], be(pow)));
    }
    t
}

/// BNO055: PAGE_ID = 0, CHIP_ID reads 0xA0, SYS_TRIGGER = RST_SYS, PWR_MODE = normal,
/// SYS_TRIGGER = 0, OPR_MODE = NDOF (0x0C). The driver rewrites PAGE_ID before each step.
pub fn bno_init(addr: u8) -> Vec<T> {
    let page = || T::write(addr, vec![0x07, 0x00]);
    vec![
        page(),
        page(),
        T::write_read(addr, vec![0x00], vec![0xA0]),
        page(),
        T::write(addr, vec![0x3F, 0x20]),
        page(),
        T::write(addr, vec![0x3E, 0x00]),
        T::write(addr, vec![0x3F, 0x00]),
        page(),
        T::write(addr, vec![0x3D, 0x0C]),
    ]
}

/// Euler read: heading, roll, pitch little-endian, 16 LSB per degree.
pub fn bno_read(addr: u8, heading_deg: f64) -> Vec<T> {
    let h = (heading_deg * 16.0).round() as i16;
    let [lo, hi] = h.to_le_bytes();
    vec![
        T::write(addr, vec![0x07, 0x00]),
        T::write_read(addr, vec![0x1A], vec![lo, hi, 0, 0, 0, 0]),
    ]
}
