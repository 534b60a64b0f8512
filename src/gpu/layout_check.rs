//! Test support: a Rust `#[repr(C)]` struct a shader reads as a uniform must have the byte
//! layout naga gives its WGSL twin — the same size and, for every member the WGSL names (not
//! `_pad…`), a Rust field of the same name at the same offset.

/// `[(name, offset)]` of a Rust struct's fields, for [`assert_wgsl_layout`].
#[macro_export]
#[doc(hidden)]
macro_rules! field_offsets {
    ($ty:ty { $($field:ident),* $(,)? }) => {
        &[$((stringify!($field), std::mem::offset_of!($ty, $field))),*]
    };
}

/// Panics unless WGSL struct `wgsl` of shader `shader` (composed as the device would get it) is
/// `size` bytes with every named member at the offset of the Rust field of that name.
pub fn assert_wgsl_layout(shader: &str, wgsl: &str, size: usize, fields: &[(&str, usize)]) {
    let text = super::shader::source(shader).composed(wgpu::TextureFormat::Rgba32Float);
    let module = naga::front::wgsl::parse_str(&text).unwrap_or_else(|e| panic!("{shader}: {e}"));
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(wgsl))
        .unwrap_or_else(|| panic!("{shader}.wgsl has no struct {wgsl}"));
    let naga::TypeInner::Struct { members, span } = &ty.1.inner else { panic!("{shader}: {wgsl} is not a struct") };
    assert_eq!(*span as usize, size, "{shader}: struct {wgsl} is {span} bytes in WGSL, {size} in Rust");
    let mut named = 0;
    for m in members {
        let name = m.name.as_deref().unwrap_or("");
        if name.starts_with('_') {
            continue;
        }
        named += 1;
        let rust = fields
            .iter()
            .find(|f| f.0 == name)
            .unwrap_or_else(|| panic!("{shader}: {wgsl}.{name} has no Rust field of that name (Rust: {fields:?})"));
        assert_eq!(rust.1, m.offset as usize, "{shader}: {wgsl}.{name} at {} in WGSL, {} in Rust", m.offset, rust.1);
    }
    let rust_named = fields.iter().filter(|f| !f.0.starts_with('_')).count();
    assert_eq!(named, rust_named, "{shader}: {wgsl} names {named} members, the Rust struct {rust_named}");
}
