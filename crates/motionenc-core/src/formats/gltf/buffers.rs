//! The bytes behind a file's animations: the buffers their accessors read (the .glb's own, data
//! URIs, files beside the .gltf), and the views among them that meshopt compressed, decoded.
//! Only what animations read is loaded, so a character's meshes and textures cost nothing.

use std::collections::HashMap;
use std::path::Path;

use base64::Engine as _;
use gltf_json as json;

use super::error::GltfErrorKind as Kind;
use super::meshopt;

/// Which buffer views the animations read: their accessors' views and sparse views.
fn animation_views(root: &json::Root) -> Vec<usize> {
    let mut views = Vec::new();
    let mut add = |accessor: usize| {
        if let Some(a) = root.accessors.get(accessor) {
            views.extend(a.buffer_view.map(|v| v.value()));
            if let Some(s) = &a.sparse {
                views.push(s.indices.buffer_view.value());
                views.push(s.values.buffer_view.value());
            }
        }
    };
    for animation in &root.animations {
        for sampler in &animation.samplers {
            add(sampler.input.value());
            add(sampler.output.value());
        }
    }
    views.sort_unstable();
    views.dedup();
    views
}

fn view_compression(root: &json::Root, view: usize) -> Result<Option<meshopt::Compressed>, Kind> {
    let Some(ext) = &root.buffer_views[view].extensions else {
        return Ok(None);
    };
    meshopt::compressed(&ext.others).map_err(|problem| Kind::Meshopt { view, problem })
}

/// The data of every buffer the animations read; `None` for the others.
pub(super) fn load_buffers(
    root: &json::Root,
    bin: Option<&[u8]>,
    folder: Option<&Path>,
) -> Result<Vec<Option<Vec<u8>>>, Kind> {
    let mut needed = vec![false; root.buffers.len()];
    for view in animation_views(root) {
        match view_compression(root, view)? {
            Some(c) => {
                let n = needed.len();
                *needed.get_mut(c.buffer).ok_or(Kind::Meshopt {
                    view,
                    problem: format!("compressed data in buffer {}, of {n}", c.buffer),
                })? = true;
            }
            None => needed[root.buffer_views[view].buffer.value()] = true,
        }
    }
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        if !needed[i] {
            buffers.push(None);
            continue;
        }
        let problem = |problem: String| Kind::Buffer { buffer: i, problem };
        let data = match (&buffer.uri, i, bin) {
            (None, 0, Some(bin)) => bin.to_vec(),
            (None, _, _) => {
                buffers.push(None);
                continue;
            }
            (Some(uri), _, _) if uri.starts_with("data:") => {
                let (_, payload) = uri
                    .split_once(";base64,")
                    .ok_or_else(|| problem(String::from("a data URI that is not base64")))?;
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| problem(format!("bad base64 data: {e}")))?
            }
            (Some(uri), _, _) => {
                let name = percent_encoding::percent_decode_str(uri).decode_utf8_lossy();
                if name.contains("://") {
                    return Err(problem(format!("`{uri}` is not a relative file name")));
                }
                let folder = folder.ok_or_else(|| {
                    problem(format!(
                        "external file `{name}` with no folder to find it in"
                    ))
                })?;
                let file = folder.join(name.as_ref());
                std::fs::read(&file)
                    .map_err(|e| problem(format!("cannot read {}: {e}", file.display())))?
            }
        };
        if (data.len() as u64) < buffer.byte_length.0 {
            return Err(problem(format!(
                "{} bytes of data, but it declares {}",
                data.len(),
                buffer.byte_length.0
            )));
        }
        buffers.push(Some(data));
    }
    Ok(buffers)
}

/// The animations' meshopt-compressed views, decoded.
pub(super) fn decode_views(
    root: &json::Root,
    buffers: &[Option<Vec<u8>>],
) -> Result<HashMap<usize, Vec<u8>>, Kind> {
    let mut decoded = HashMap::new();
    for view in animation_views(root) {
        let Some(c) = view_compression(root, view)? else {
            continue;
        };
        let problem = |problem: String| Kind::Meshopt { view, problem };
        let source = buffers[c.buffer]
            .as_deref()
            .and_then(|b| b.get(c.offset..c.offset.checked_add(c.length)?))
            .ok_or_else(|| {
                problem(format!(
                    "compressed bytes {}..{} are not in buffer {}",
                    c.offset,
                    c.offset.saturating_add(c.length),
                    c.buffer
                ))
            })?;
        let bytes = c.decode(source).map_err(problem)?;
        let declared = root.buffer_views[view].byte_length.0;
        if (bytes.len() as u64) < declared {
            return Err(problem(format!(
                "decodes to {} bytes, but the view declares {declared}",
                bytes.len()
            )));
        }
        decoded.insert(view, bytes);
    }
    Ok(decoded)
}
