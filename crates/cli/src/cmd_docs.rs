//! `mpeg4face completions SHELL` and `mpeg4face man`: shell completion scripts (clap_complete) and
//! roff manual pages (clap_mangen), both generated from the same argument definitions as `--help`, so
//! they always describe the binary that prints them.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, CommandFactory};
use clap_complete::Shell;

use crate::exit::user;

#[derive(Args)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, elvish or powershell.
    #[arg(value_enum)]
    pub shell: Shell,
}

#[derive(Args)]
pub struct ManArgs {
    /// Folder to write `mpeg4face.1` and `mpeg4face-SUBCOMMAND.1` into (created if missing);
    /// without it the main page goes to stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run_completions<C: CommandFactory>(a: &CompletionsArgs) -> anyhow::Result<()> {
    let mut cmd = C::command();
    let mut out = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, "mpeg4face", &mut out);
    std::io::stdout().lock().write_all(&out).context("writing to stdout")?;
    Ok(())
}

/// One page's roff text.
fn render(cmd: clap::Command) -> anyhow::Result<Vec<u8>> {
    let mut page = Vec::new();
    clap_mangen::Man::new(cmd).render(&mut page).context("rendering a manual page")?;
    Ok(page)
}

pub fn run_man<C: CommandFactory>(a: &ManArgs) -> anyhow::Result<()> {
    let mut cmd = C::command();
    // propagates the global options (`--quiet`) into every subcommand's page
    cmd.build();
    let Some(dir) = &a.output else {
        std::io::stdout().lock().write_all(&render(cmd)?).context("writing to stdout")?;
        return Ok(());
    };
    std::fs::create_dir_all(dir).map_err(|e| user(format!("{}: {e}", dir.display())))?;
    let mut written = 0;
    let mut write = |name: String, cmd: clap::Command| -> anyhow::Result<()> {
        let path = dir.join(format!("{name}.1"));
        fba::write_atomic(&path, &render(cmd)?).map_err(user)?;
        written += 1;
        Ok(())
    };
    let cmd = cmd.name("mpeg4face");
    for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
        let name = format!("mpeg4face-{}", sub.get_name());
        // clap names are `&'static str` (its "string" feature is off); a page's name lives as long
        // as this short command anyway.
        let page_name: &'static str = Box::leak(name.clone().into_boxed_str());
        write(name, sub.clone().name(page_name))?;
    }
    write("mpeg4face".into(), cmd)?;
    crate::terminal::info!("wrote {written} manual pages to {}", dir.display());
    Ok(())
}
