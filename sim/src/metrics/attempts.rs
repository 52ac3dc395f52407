//! Offensive attempts of one fist (see the module docs for the definition).

/// Tracks one fist's attempts across control steps.
#[derive(Clone, Debug, Default)]
pub struct AttemptTracker {
    active: bool,
    landed_current: bool,
    /// Attempts started.
    pub attempts: u32,
    /// Attempts during which the fist registered a hit.
    pub landed: u32,
}

impl AttemptTracker {
    /// Feeds one control step: the fist's closing speed toward the opponent
    /// torso (m/s, positive when approaching), its distance to it (m),
    /// whether it hit this step, and the thresholds.
    pub fn update(&mut self, closing_speed: f64, distance: f64, hit: bool, speed: f64, range: f64) {
        if !self.active && closing_speed > speed && distance < range {
            self.active = true;
            self.landed_current = false;
            self.attempts += 1;
        }
        if self.active {
            if hit && !self.landed_current {
                self.landed_current = true;
                self.landed += 1;
            }
            if closing_speed < 0.5 * speed {
                self.active = false;
            }
        }
    }

    /// `landed / attempts`, or 0 with no attempts.
    pub fn rate(&self) -> f64 {
        if self.attempts == 0 {
            0.0
        } else {
            self.landed as f64 / self.attempts as f64
        }
    }
}
