//! `--gui` and its companions for `platoon run`, and the display check that `platoon replay` shares.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::InputError;
use crate::world::sumo_gui::GuiOptions;

/// Flags that open a SUMO run in sumo-gui.
#[derive(Args, Debug, Clone, Default)]
pub struct GuiArgs {
    /// Show the run in sumo-gui (needs a display: DISPLAY set and its X server reachable); the
    /// followers are coloured by spacing error and the view follows the platoon
    #[arg(long)]
    pub gui: bool,
    /// With --gui: simulated seconds per wall-clock second (1: real time, 0: as fast as it goes)
    #[arg(long, value_name = "X", default_value_t = 1.0, requires = "gui", value_parser = parse_speed)]
    pub gui_speed: f64,
    /// With --gui: save a sumo-gui screenshot (PNG) at simulated time TIME_S [default: the end]
    #[arg(long, value_name = "FILE[@TIME_S]", requires = "gui", value_parser = parse_screenshot)]
    pub gui_screenshot: Option<Screenshot>,
}

/// A screenshot to take: where, and at which simulated time (None: at the end).
#[derive(Debug, Clone, PartialEq)]
pub struct Screenshot {
    pub file: PathBuf,
    pub time_s: Option<f64>,
}

/// Parses FILE or FILE@TIME_S.
pub fn parse_screenshot(s: &str) -> Result<Screenshot, String> {
    let (file, time_s) = match s.rsplit_once('@') {
        Some((file, t)) => {
            let t: f64 = t
                .parse()
                .map_err(|_| format!("TIME_S in {s:?} is not a number of seconds"))?;
            if !(t.is_finite() && t >= 0.0) {
                return Err(format!("TIME_S in {s:?} must be finite and >= 0"));
            }
            (file, Some(t))
        }
        None => (s, None),
    };
    if !file.to_ascii_lowercase().ends_with(".png") {
        return Err(format!("{file:?}: the screenshot is a PNG, name it *.png"));
    }
    Ok(Screenshot {
        file: PathBuf::from(file),
        time_s,
    })
}

/// Parses a replay or run speed: finite and >= 0.
pub fn parse_speed(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!(
            "{s:?} is not a speed: a finite number >= 0 (1 = real time)"
        )),
    }
}

impl GuiArgs {
    /// The options for the SUMO world when --gui is on, after checking the display.
    pub fn options(&self, scenario: &Path) -> Result<Option<GuiOptions>, InputError> {
        if !self.gui {
            return Ok(None);
        }
        require_display(scenario, "--gui")?;
        Ok(Some(options(self.gui_speed, self.gui_screenshot.as_ref())))
    }

    /// Refuses --gui for a command without SUMO (`platoon sim`).
    pub fn refuse(&self, scenario: &Path, why: &str) -> Result<(), InputError> {
        if self.gui {
            return Err(InputError::new(scenario, "--gui", why));
        }
        Ok(())
    }
}

/// The world's options from a speed and a screenshot request.
pub fn options(speed: f64, shot: Option<&Screenshot>) -> GuiOptions {
    GuiOptions {
        speed,
        screenshot: shot.map(|s| absolute(&s.file)),
        screenshot_time_s: shot.and_then(|s| s.time_s),
    }
}

/// Fails when a screenshot was asked for and sumo-gui did not save it.
pub fn check_screenshot(options: Option<&GuiOptions>) -> anyhow::Result<()> {
    match options.and_then(|o| o.screenshot.as_ref()) {
        Some(f) if !f.is_file() => Err(anyhow::anyhow!(
            "sumo-gui did not save the screenshot {}",
            f.display()
        )),
        _ => Ok(()),
    }
}

/// sumo-gui runs in its own directory: give it the file as the user meant it.
fn absolute(p: &Path) -> PathBuf {
    std::env::current_dir().map_or_else(|_| p.to_path_buf(), |d| d.join(p))
}

/// Checks that DISPLAY is set and its X server accepts a connection; the error names `flag`.
pub fn require_display(file: &Path, flag: &str) -> Result<(), InputError> {
    let fail = |why: String| {
        Err(InputError::new(
            file,
            flag,
            format!(
                "{why}: sumo-gui needs a display (on a headless machine: xvfb-run -a platoon ...)"
            ),
        ))
    };
    let display = match std::env::var("DISPLAY") {
        Ok(d) if !d.is_empty() => d,
        _ => return fail("DISPLAY is unset".into()),
    };
    match x_server_reachable(&display) {
        Ok(()) => Ok(()),
        Err(e) => fail(format!("DISPLAY={display} is unreachable ({e})")),
    }
}

/// Connects to the X server that `display` ("[host]:N[.S]") names: its unix socket for a local
/// display, TCP port 6000 + N for a host.
fn x_server_reachable(display: &str) -> std::io::Result<()> {
    let bad = || std::io::Error::other("not of the form [host]:N[.S]");
    let (host, rest) = display.rsplit_once(':').ok_or_else(bad)?;
    let n: u16 = rest
        .split('.')
        .next()
        .and_then(|n| n.parse().ok())
        .ok_or_else(bad)?;
    let host = host.strip_prefix("unix").unwrap_or(host);
    if host.is_empty() {
        std::os::unix::net::UnixStream::connect(format!("/tmp/.X11-unix/X{n}")).map(|_| ())
    } else {
        let addr = (host, 6000u16.saturating_add(n));
        std::net::TcpStream::connect(addr).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screenshot_specs_parse() {
        let s = parse_screenshot("a/shot.png@2.5").unwrap();
        assert_eq!(s.file, PathBuf::from("a/shot.png"));
        assert_eq!(s.time_s, Some(2.5));
        assert_eq!(parse_screenshot("shot.PNG").unwrap().time_s, None);
        assert!(parse_screenshot("shot.png@-1").is_err());
        assert!(parse_screenshot("shot.png@x").is_err());
        assert!(parse_screenshot("shot.jpg").is_err());
    }

    #[test]
    fn a_display_without_a_number_is_refused() {
        assert!(x_server_reachable("nonsense").is_err());
        assert!(x_server_reachable(":x").is_err());
    }
}
