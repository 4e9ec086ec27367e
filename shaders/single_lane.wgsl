// Subgroups of one lane, for adapters without subgroup operations (wgpu::Features::SUBGROUP;
// GL, for one). Prepended to a module that uses them, these user functions take the place of
// the built-ins (WGSL lets a module's declarations shadow them): each lane is its own subgroup,
// so every result is exact. The passes pick their plain iteration on such an adapter anyway;
// this only lets the one module validate there.

fn subgroupMin(value: u32) -> u32 {
    return value;
}

fn subgroupBroadcastFirst(value: u32) -> u32 {
    return value;
}

fn subgroupAll(value: bool) -> bool {
    return value;
}
