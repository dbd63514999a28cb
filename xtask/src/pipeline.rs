//! placeholder
pub(crate) fn run(_args: Args) -> anyhow::Result<()> { anyhow::bail!("not yet") }
#[derive(clap::Args)] pub(crate) struct Args {}
