//! `facebake blender-addon`: writes the Blender add-on (tools/blender_addon, built
//! into the binary) as a zip that Blender's Preferences > Add-ons > Install takes.

use std::path::PathBuf;

use clap::Args;

use crate::error::{Error, Result};

/// The add-on's files: path inside the zip, contents.
const FILES: [(&str, &str); 1] =
    [("facebake/__init__.py", include_str!("../../tools/blender_addon/facebake/__init__.py"))];

#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  facebake blender-addon -o facebake_blender.zip\n\nThen in Blender: Edit > Preferences > Add-ons > Install..., pick the zip, tick \"facebake\".\nSee docs/BLENDER.md."
)]
pub struct BlenderAddonArgs {
    /// The zip to write.
    #[arg(short, long, value_name = "ZIP", default_value = "facebake_blender.zip")]
    pub output: PathBuf,
}

/// Writes the zip.
pub fn run(a: &BlenderAddonArgs) -> Result<()> {
    let files: Vec<(&str, &[u8])> = FILES.iter().map(|(n, t)| (*n, t.as_bytes())).collect();
    let zip = crate::write::zip::stored(&files)
        .ok_or_else(|| Error::input("command line", "the add-on does not fit in a zip"))?;
    crate::write::atomic::write_bytes(&a.output, &zip)?;
    crate::say!(
        "wrote {} ({} bytes): install it in Blender with Edit > Preferences > Add-ons > Install...",
        a.output.display(),
        zip.len()
    );
    Ok(())
}
