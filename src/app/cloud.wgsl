// The point-cloud material: the vertex colour, nothing else (no lighting, no textures).
// StandardMaterial's fragment shader, even unlit, cost ~1 µs a fragment on Mesa's
// lavapipe; this one is a load and a store.
#import bevy_pbr::forward_io::VertexOutput

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
#ifdef VERTEX_COLORS
    return in.color;
#else
    return vec4<f32>(1.0, 1.0, 1.0, 1.0);
#endif
}
