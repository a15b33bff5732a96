//! The effective config `check-config` prints: every default written out, the wheel table and
//! the Jacobian as comments.

use super::Config;

impl Config {
    /// The effective config as TOML (every default written out), with the derived wheel table
    /// as comments.
    pub fn to_effective_toml(&self) -> String {
        let body = toml::to_string(&self.raw).unwrap_or_else(|e| format!("# cannot print: {e}\n"));
        let mut out = String::from("# effective faultmon configuration (defaults filled in)\n");
        out.push_str("# wheels (position_rad order): name  x_m  y_m  heading_deg  roller_deg  radius_m  |  J row (rad per m, m, rad)\n");
        for (w, row) in self.wheels.iter().zip(self.kinematics.jacobian()) {
            out.push_str(&format!(
                "#   {:<12} {:>7.4} {:>7.4} {:>8.2} {:>7.2} {:>7.4}  |  [{:>9.4}, {:>9.4}, {:>9.4}]\n",
                w.name,
                w.x_m,
                w.y_m,
                w.heading_rad.to_degrees(),
                w.roller_rad.to_degrees(),
                w.radius_m,
                row[0],
                row[1],
                row[2]
            ));
        }
        out.push('\n');
        out.push_str(&body);
        out
    }
}

impl Config {
    /// The config's identity, `fnv1a64:` and 16 hex digits of FNV-1a over the effective TOML
    /// ([`Config::to_effective_toml`]): two files that differ only in comments or in spelling
    /// out a default are the same config. What the fleet's state and every flight recording
    /// carry, so that an owner sees which robots run which config. An identifier, not a
    /// signature (nothing is trusted because of it), and no hash crate in the daemon.
    pub fn fingerprint(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in self.to_effective_toml().bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("fnv1a64:{h:016x}")
    }
}
