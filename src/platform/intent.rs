//! The command an Android intent extra carries (`--es refllab "profile
//! --frames 300 --json profile.json"`).
//!
//! Why not clap: the command line lives in the binary, and the APK is the
//! library alone. This parser accepts the subset of `refllab profile` that
//! makes sense on a tablet, with the same spelling, and rejects anything
//! else loudly (in the log) rather than guessing. Output names are file
//! names only: they are written to the app's external files directory,
//! where `adb pull` finds them.

use crate::passes::forward::ReflectionMode;

/// A profile run, as `refllab profile` would take it.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileRequest {
    pub frames: u32,
    pub warmup: u32,
    /// The offscreen size (default 1280×720); the profile runs headless, as on the desktop.
    pub size: (u32, u32),
    pub reflections: ReflectionMode,
    pub msaa: u32,
    pub json: Option<String>,
    pub csv: Option<String>,
    pub plot: Option<String>,
}

impl Default for ProfileRequest {
    fn default() -> Self {
        ProfileRequest {
            frames: 120,
            warmup: 30,
            size: (1280, 720),
            reflections: ReflectionMode::Local,
            msaa: 1,
            json: None,
            csv: None,
            plot: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum IntentCommand {
    /// No extra: the interactive viewer.
    View,
    Profile(ProfileRequest),
}

fn file_name(flag: &str, v: &str) -> Result<String, String> {
    let ok = !v.is_empty() && !v.contains('/') && v != "." && v != "..";
    if ok { Ok(v.to_string()) } else { Err(format!("{flag} takes a file name (no directories), got {v:?}")) }
}

fn size(v: &str) -> Result<(u32, u32), String> {
    if let Some(p) = crate::bench::preset(v) {
        return Ok(p);
    }
    let (w, h) = v.split_once('x').ok_or_else(|| format!("expected WxH or a preset, got {v:?}"))?;
    let parse = |s: &str| s.parse::<u32>().ok().filter(|n| (1..=16384).contains(n));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("size {v:?} out of range (1..=16384 per side)")),
    }
}

/// Parse the extra's text; an empty or absent extra is [`IntentCommand::View`].
pub fn parse(extra: Option<&str>) -> Result<IntentCommand, String> {
    let words: Vec<&str> = extra.unwrap_or("").split_whitespace().collect();
    let Some((&cmd, args)) = words.split_first() else { return Ok(IntentCommand::View) };
    if cmd != "profile" {
        return Err(format!("unknown command {cmd:?}: the APK runs `profile [options]` or nothing"));
    }
    let mut r = ProfileRequest::default();
    let mut it = args.iter();
    while let Some(&flag) = it.next() {
        let v = *it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let num =
            |lo: u32, hi: u32| v.parse::<u32>().ok().filter(|n| (lo..=hi).contains(n)).ok_or_else(|| format!("{flag}: bad number {v:?}"));
        match flag {
            "--frames" => r.frames = num(1, 1_000_000)?,
            "--warmup" => r.warmup = num(0, 1_000_000)?,
            "--size" | "--preset" => r.size = size(v)?,
            "--msaa" if v == "1" || v == "4" => r.msaa = num(1, 4)?,
            "--reflections" => {
                r.reflections = match v {
                    "off" => ReflectionMode::Off,
                    "infinite" => ReflectionMode::Infinite,
                    "local" => ReflectionMode::Local,
                    _ => return Err(format!("--reflections must be off, infinite or local, got {v:?}")),
                }
            }
            "--json" => r.json = Some(file_name(flag, v)?),
            "--csv" => r.csv = Some(file_name(flag, v)?),
            "--plot" => r.plot = Some(file_name(flag, v)?),
            _ => {
                return Err(format!(
                    "unsupported option {flag} {v} (the APK takes --frames --warmup --size --preset --msaa --reflections --json --csv --plot)"
                ));
            }
        }
    }
    Ok(IntentCommand::Profile(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_command_parses() {
        let c = parse(Some("profile --frames 300 --json profile.json --csv p.csv --plot p.png --preset nexus10")).unwrap();
        let want = ProfileRequest {
            frames: 300,
            size: (2560, 1600),
            json: Some("profile.json".into()),
            csv: Some("p.csv".into()),
            plot: Some("p.png".into()),
            ..ProfileRequest::default()
        };
        assert_eq!(c, IntentCommand::Profile(want));
        assert_eq!(parse(None).unwrap(), IntentCommand::View);
        assert_eq!(parse(Some("  ")).unwrap(), IntentCommand::View);
    }

    #[test]
    fn bad_extras_are_errors_that_say_why() {
        let cases = [
            ("render", "unknown command"),
            ("profile --frames", "needs a value"),
            ("profile --frames 0", "bad number"),
            ("profile --json ../x.json", "file name"),
            ("profile --size 9x99999", "out of range"),
            ("profile --msaa 2", "unsupported option"),
            ("profile --reflections shiny", "off, infinite or local"),
            ("profile --suite true", "unsupported option"),
        ];
        for (text, why) in cases {
            let e = parse(Some(text)).unwrap_err();
            assert!(e.contains(why), "{text}: {e}");
        }
        let r = parse(Some("profile --msaa 4 --reflections off --size 640x360")).unwrap();
        let IntentCommand::Profile(r) = r else { panic!() };
        assert_eq!((r.msaa, r.reflections, r.size), (4, ReflectionMode::Off, (640, 360)));
    }
}
