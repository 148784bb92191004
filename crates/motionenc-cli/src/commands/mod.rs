//! One module per subcommand.

pub mod fit;

/// Prints an error as one `error:` line (the causes joined with `: `), plus a hint line
/// when the error carries one.
pub fn report(e: &anyhow::Error) {
    let mut line = String::new();
    for (i, cause) in e.chain().enumerate() {
        let text = cause.to_string();
        if i > 0 {
            // Skip causes already spelled out by their context.
            if line.contains(&text) {
                continue;
            }
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    eprintln!("error: {line}");
}
