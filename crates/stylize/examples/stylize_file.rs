//! Stylizes a mesh file and prints the report as JSON: `stylize_file MESH [PARAMS_TOML]`.

use std::ops::ControlFlow;
use std::path::Path;

use cubist_mesh::{CleanParams, clean};
use cubist_stylize::{Params, Stylizer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        return Err("usage: stylize_file MESH [PARAMS_TOML]".into());
    };
    let mesh = clean(&cubist_io::read_mesh(Path::new(path))?, &CleanParams::default()).mesh;
    let params: Params = match args.get(2) {
        Some(text) => toml::from_str(text)?,
        None => Params::default(),
    };
    let stylizer = Stylizer::new(&mesh, &params)?;
    let verbose = std::env::var_os("VERBOSE").is_some();
    let out = stylizer.run(None, &mut |info| {
        if verbose {
            eprintln!("{info:?}");
        }
        ControlFlow::Continue(())
    })?;
    println!("{}", serde_json::to_string_pretty(&out.report)?);
    Ok(())
}
