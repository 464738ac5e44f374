//! [`ConvergenceLog`]: the optimiser's steps, and the two files made from them beside a design
//! (`convergence.csv`, `convergence.svg`).

use crate::chart::{Panel, stacked_chart};
use crate::optimize::Step;

/// The optimiser's log, one [`Step`] per report, in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ConvergenceLog {
    pub steps: Vec<Step>,
}

impl ConvergenceLog {
    /// `iteration,seconds,batch,energy,psnr_db,temperature,acceptance`, one row per step, fixed
    /// precision; the last two are empty for a method without sweeps (the paper's).
    pub fn csv(&self) -> Vec<u8> {
        let mut out =
            String::from("iteration,seconds,batch,energy,psnr_db,temperature,acceptance\n");
        let opt = |v: Option<f64>, f: fn(f64) -> String| v.map(f).unwrap_or_default();
        for s in &self.steps {
            out.push_str(&format!(
                "{},{:.4},{},{:.6},{:.4},{},{}\n",
                s.iteration,
                s.seconds,
                s.batch,
                s.energy,
                s.psnr_db,
                opt(s.temperature, |t| format!("{t:.6e}")),
                opt(s.acceptance, |a| format!("{a:.5}")),
            ));
        }
        out.into_bytes()
    }

    /// A plot like the paper's Fig. 11: physical PSNR (top) and the method's energy (below)
    /// against time; with the exact method also the sweeps' temperature (0 for greedy sweeps
    /// and swap passes) and the share of tried moves that were made.
    pub fn svg(&self) -> Vec<u8> {
        let t: Vec<f64> = self.steps.iter().map(|s| s.seconds).collect();
        let psnr: Vec<f64> = self.steps.iter().map(|s| s.psnr_db).collect();
        let energy: Vec<f64> = self.steps.iter().map(|s| s.energy).collect();
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let temperature: Vec<f64> = self.steps.iter().map(|s| nan(s.temperature)).collect();
        let acceptance: Vec<f64> = self.steps.iter().map(|s| nan(s.acceptance)).collect();
        let mut panels = vec![
            Panel {
                label: "physical PSNR (dB)",
                colour: "#1f4fb4",
                values: &psnr,
            },
            Panel {
                label: "energy (squared error)",
                colour: "#b4231f",
                values: &energy,
            },
        ];
        if temperature.iter().any(|v| v.is_finite()) {
            panels.push(Panel {
                label: "temperature of the sweep (0: greedy)",
                colour: "#b47a1f",
                values: &temperature,
            });
            panels.push(Panel {
                label: "share of tried moves made",
                colour: "#2f8f3f",
                values: &acceptance,
            });
        }
        stacked_chart(&t, "s", "time", &panels).into_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(iteration: usize, temperature: Option<f64>) -> Step {
        Step {
            iteration,
            seconds: iteration as f64 * 0.5,
            batch: 3,
            energy: 10.0 - iteration as f64,
            psnr_db: 12.0 + iteration as f64,
            temperature,
            acceptance: temperature.map(|_| 0.25),
        }
    }

    #[test]
    fn annealing_columns_are_written_and_plotted_only_when_there() {
        let exact = ConvergenceLog {
            steps: vec![step(0, None), step(1, Some(0.002)), step(2, Some(0.0))],
        };
        let csv = String::from_utf8(exact.csv()).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(
            rows[0],
            "iteration,seconds,batch,energy,psnr_db,temperature,acceptance"
        );
        assert!(rows[1].ends_with(",,"), "{}", rows[1]);
        assert!(rows[2].ends_with(",2.000000e-3,0.25000"), "{}", rows[2]);
        let svg = String::from_utf8(exact.svg()).unwrap();
        assert_eq!(svg.matches("<polyline").count(), 4);
        assert!(svg.contains("temperature") && !svg.contains("NaN"));
        let paper = ConvergenceLog {
            steps: vec![step(0, None), step(1, None)],
        };
        let svg = String::from_utf8(paper.svg()).unwrap();
        assert_eq!(svg.matches("<polyline").count(), 2);
    }
}
