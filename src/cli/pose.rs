//! The pose flags shared by `eval` and `render`.

use clap::Args;

use crate::error::{Error, Result};
use crate::input::facs::Facs;
use crate::model::pose::{parse_action_unit, parse_assignment, PoseBuilder};
use crate::model::{FaceModel, Pose};

/// What to pose: any mix adds up.
#[derive(Args, Debug, Clone, Default)]
pub struct PoseArgs {
    /// A basic expression (Table 3): happiness, surprise, fear, sadness, disgust, anger.
    #[arg(long, value_name = "NAME")]
    pub expression: Option<String>,
    /// An emotion of Table 2, by name or number 1-34.
    #[arg(long, value_name = "NAME")]
    pub emotion: Option<String>,
    /// An Action Unit with optional side and weight: 12, 12L=0.5, AU4_R=1 (repeatable).
    #[arg(long = "au", value_name = "AU[=W]")]
    pub action_units: Vec<String>,
    /// A muscle instance or kind with a contraction rate: zygomaticus_major_L=0.3 (repeatable).
    #[arg(long = "muscle", value_name = "NAME=K")]
    pub muscles: Vec<String>,
    /// Extra jaw rotation, degrees, from -90 to 90.
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true)]
    pub jaw: f64,
    /// Scales every contraction rate and the jaw angle, from -10 to 10 (the pose must
    /// stay within the model's range: every rate within ±10, the jaw within ±90°).
    #[arg(long, value_name = "F", default_value_t = 1.0, allow_negative_numbers = true)]
    pub intensity: f64,
}

impl PoseArgs {
    /// The pose these flags describe.
    pub fn pose(&self, model: &FaceModel, facs: &Facs) -> Result<Pose> {
        self.check()?;
        let mut b = PoseBuilder::new(model, facs).jaw(self.jaw);
        if let Some(e) = &self.expression {
            b = b.expression(e, 1.0)?;
        }
        if let Some(e) = &self.emotion {
            b = b.emotion(e, 1.0)?;
        }
        for spec in &self.action_units {
            let (au, sides, w) = parse_action_unit(spec)?;
            b = b.action_unit(au, sides, w)?;
        }
        for spec in &self.muscles {
            let (name, k) = parse_assignment(spec)?;
            b = b.muscle(name, k)?;
        }
        let pose = b.build().scaled(self.intensity);
        pose.check_range().map_err(|m| Error::input("command line", format!("the pose has {m}")))?;
        Ok(pose)
    }

    /// No expression, emotion, AU, muscle or jaw angle is given.
    pub fn is_rest(&self) -> bool {
        self.expression.is_none()
            && self.emotion.is_none()
            && self.action_units.is_empty()
            && self.muscles.is_empty()
            && self.jaw == 0.0
    }

    /// `--intensity` and `--jaw` finite and within their ranges.
    pub fn check(&self) -> Result<()> {
        use crate::input::limits::{number, MAX_INTENSITY};
        number("command line", "--intensity", self.intensity, -MAX_INTENSITY..=MAX_INTENSITY)?;
        number("command line", "--jaw", self.jaw, -Pose::MAX_JAW_DEG..=Pose::MAX_JAW_DEG)?;
        Ok(())
    }

    /// A short file-name-friendly label (with the intensity when it is not 1, so
    /// `--intensity 0.7` does not overwrite the full-strength file).
    pub fn label(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        parts.extend(self.expression.iter().cloned());
        parts.extend(self.emotion.iter().cloned());
        parts.extend(self.action_units.iter().map(|a| format!("AU{}", a.replace('=', "-"))));
        parts.extend(self.muscles.iter().map(|m| m.replace('=', "-")));
        if self.jaw != 0.0 {
            parts.push(format!("jaw{}", self.jaw));
        }
        if parts.is_empty() {
            parts.push("neutral".into());
        }
        let label = parts.join("+");
        if self.intensity == 1.0 {
            label
        } else {
            format!("{label}@{}", self.intensity)
        }
    }
}
