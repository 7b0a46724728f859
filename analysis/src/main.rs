//! `drifter`: command-line front end of the analysis pipeline (see [`cli`]).
//!
//! Every subcommand takes its scenario from `--case` (a `paper` preset) or `--scenario FILE.toml`
//! and may override the sign convention with `--convention`. Errors end the program with the
//! whole message on standard error (the file, field or flag it concerns, and its causes) and a
//! non-zero exit code: 1 when a command fails, 2 when the command line is invalid, 3 and 4 when
//! `estimate` wrote an estimate it cannot vouch for (verdict `inconsistent`, `ambiguous`).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    let parsed = match cli::try_parse() {
        Ok(parsed) => parsed,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                // Help cut short by its reader (`drifter --help | head`) is still a success.
                let _ = std::io::Write::write_all(&mut std::io::stdout(), e.to_string().as_bytes());
                return ExitCode::SUCCESS;
            }
            let text = e.to_string();
            eprint!("drifter: {}", text.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
    };
    match cli::run(parsed) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let mut text = e.to_string();
            let mut source = std::error::Error::source(&e);
            while let Some(s) = source {
                let s_text = s.to_string();
                if !text.contains(&s_text) {
                    text.push_str(&format!(": {s_text}"));
                }
                source = s.source();
            }
            eprintln!("drifter: {text}");
            ExitCode::from(e.exit_code())
        }
    }
}
