//! Semantic validation of a parsed pin / address table.

use super::table::{CompassKind, EscChannel, PinTable, ServoChannel};
use crate::{RUDDER_LIMIT_DEG, SAIL_LIMIT_DEG};
use sailbench_params::ParamsError;

/// Shortest and longest pulse any output may be configured to, microseconds.
const PULSE_RANGE_US: (f64, f64) = (500.0, 2500.0);
/// Largest allowed trim, degrees.
const TRIM_LIMIT_DEG: f64 = 15.0;

struct Checker<'a> {
    file: &'a str,
}

impl Checker<'_> {
    fn invalid(&self, key: &str, value: impl ToString, expected: impl ToString) -> ParamsError {
        ParamsError::Invalid {
            file: self.file.to_owned(),
            key: key.to_owned(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }

    /// A finite float inside `[lo, hi]`.
    fn range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.invalid(key, v, format!("a finite number in [{lo}, {hi}]")))
        }
    }

    /// A finite float `> lo` and `<= hi`.
    fn positive(&self, key: &str, v: f64, hi: f64) -> Result<(), ParamsError> {
        if v.is_finite() && v > 0.0 && v <= hi {
            Ok(())
        } else {
            Err(self.invalid(key, v, format!("a finite number in (0, {hi}]")))
        }
    }

    fn address(&self, key: &str, a: u8, lo: u8, hi: u8) -> Result<(), ParamsError> {
        if (lo..=hi).contains(&a) {
            Ok(())
        } else {
            Err(self.invalid(
                key,
                format!("{a:#04x}"),
                format!("an I2C address in {lo:#04x}..={hi:#04x}"),
            ))
        }
    }

    fn channel(&self, key: &str, ch: u8) -> Result<(), ParamsError> {
        if ch <= 15 {
            Ok(())
        } else {
            Err(self.invalid(key, ch, "a PCA9685 channel in 0..=15"))
        }
    }

    /// A PWM output `key`: its channel, and its two pulse widths (`low` below `high`), each
    /// in [`PULSE_RANGE_US`] and within the PWM period.
    fn output(
        &self,
        key: &str,
        channel: u8,
        [(low_key, low), (high_key, high)]: [(&str, f64); 2],
        period_us: f64,
    ) -> Result<(), ParamsError> {
        self.channel(&format!("{key}.channel"), channel)?;
        let (lo, hi) = PULSE_RANGE_US;
        let hi = hi.min(period_us);
        self.range(&format!("{key}.{low_key}"), low, lo, hi)?;
        self.range(&format!("{key}.{high_key}"), high, lo, hi)?;
        if high <= low {
            return Err(self.invalid(
                &format!("{key}.{high_key}"),
                high,
                format!("more than {key}.{low_key} = {low}"),
            ));
        }
        Ok(())
    }

    fn servo(
        &self,
        key: &str,
        s: &ServoChannel,
        command_limit: f64,
        period_us: f64,
    ) -> Result<(), ParamsError> {
        let pulses = [
            ("min_pulse_us", s.min_pulse_us),
            ("max_pulse_us", s.max_pulse_us),
        ];
        self.output(key, s.channel, pulses, period_us)?;
        self.range(
            &format!("{key}.travel_deg"),
            s.travel_deg,
            command_limit,
            180.0,
        )?;
        self.range(
            &format!("{key}.trim_deg"),
            s.trim_deg,
            -TRIM_LIMIT_DEG,
            TRIM_LIMIT_DEG,
        )
    }

    fn esc(&self, key: &str, e: &EscChannel, period_us: f64) -> Result<(), ParamsError> {
        let pulses = [
            ("stop_pulse_us", e.stop_pulse_us),
            ("full_pulse_us", e.full_pulse_us),
        ];
        self.output(key, e.channel, pulses, period_us)
    }
}

/// Checks every value of `t`; the first violation is returned, naming `file`.
pub(super) fn validate(t: &PinTable, file: &str) -> Result<(), ParamsError> {
    let c = Checker { file };

    if t.i2c.bus.trim().is_empty() {
        return Err(c.invalid("i2c.bus", "\"\"", "a device path such as \"/dev/i2c-1\""));
    }

    let p = &t.pca9685;
    c.address("pca9685.address", p.address, 0x40, 0x7F)?;
    if p.address == 0x70 {
        return Err(c.invalid(
            "pca9685.address",
            "0x70",
            "not the PCA9685 all-call address 0x70",
        ));
    }
    c.range("pca9685.oscillator_hz", p.oscillator_hz, 1e6, 50e6)?;
    c.range("pca9685.frequency_hz", p.frequency_hz, 24.0, 200.0)?;
    let period_us = 1e6 / p.frequency_hz;
    c.servo(
        "pca9685.left_rudder",
        &p.left_rudder,
        RUDDER_LIMIT_DEG,
        period_us,
    )?;
    c.servo(
        "pca9685.right_rudder",
        &p.right_rudder,
        RUDDER_LIMIT_DEG,
        period_us,
    )?;
    c.servo("pca9685.sail", &p.sail, SAIL_LIMIT_DEG, period_us)?;
    c.esc("pca9685.left_esc", &p.left_esc, period_us)?;
    c.esc("pca9685.right_esc", &p.right_esc, period_us)?;

    let channels = [
        ("pca9685.left_rudder.channel", p.left_rudder.channel),
        ("pca9685.right_rudder.channel", p.right_rudder.channel),
        ("pca9685.sail.channel", p.sail.channel),
        ("pca9685.left_esc.channel", p.left_esc.channel),
        ("pca9685.right_esc.channel", p.right_esc.channel),
    ];
    for (i, (key, ch)) in channels.iter().enumerate() {
        if let Some((other, _)) = channels[..i].iter().find(|(_, o)| o == ch) {
            return Err(c.invalid(key, ch, format!("a channel not already used by {other}")));
        }
    }

    let ina = &t.ina219;
    c.address("ina219.address", ina.address, 0x40, 0x4F)?;
    c.positive("ina219.shunt_ohms", ina.shunt_ohms, 10.0)?;
    // The shunt ADC's full scale is 320 mV (rounded to a microampere so 0.32 / 0.1
    // is 3.2, not 3.1999999999999997).
    let i_max = (0.32 / ina.shunt_ohms * 1e6).round() / 1e6;
    c.positive(
        "ina219.max_expected_current_a",
        ina.max_expected_current_a,
        i_max,
    )?;
    if ina.calibration().is_none() {
        return Err(c.invalid(
            "ina219.max_expected_current_a",
            ina.max_expected_current_a,
            "a current whose LSB times ina219.shunt_ohms fits the 16-bit calibration register",
        ));
    }

    let cp = &t.compass;
    match cp.kind {
        CompassKind::Bno055 => c.address("compass.address", cp.address, 0x28, 0x29)?,
    }
    c.range("compass.offset_deg", cp.offset_deg, -360.0, 360.0)?;

    let addresses = [
        ("pca9685.address", p.address),
        ("ina219.address", ina.address),
        ("compass.address", cp.address),
    ];
    for (i, (key, a)) in addresses.iter().enumerate() {
        if let Some((other, _)) = addresses[..i].iter().find(|(_, o)| o == a) {
            return Err(c.invalid(
                key,
                format!("{a:#04x}"),
                format!("an address not already used by {other}"),
            ));
        }
    }
    Ok(())
}
