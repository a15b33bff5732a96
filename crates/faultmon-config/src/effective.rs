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
