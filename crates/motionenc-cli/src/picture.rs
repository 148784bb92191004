//! The size of a picture a command draws, as given on the command line.

/// A `WIDTHxHEIGHT` size in pixels, 16 to 8192 a side.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, e.g. 640x480, got `{s}`"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("`{v}` is not a whole number of pixels"))
    };
    let (w, h) = (parse(w)?, parse(h)?);
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!(
            "size {w}x{h} is out of range (16 to 8192 pixels a side)"
        ));
    }
    Ok((w, h))
}
