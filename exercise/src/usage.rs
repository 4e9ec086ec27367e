//! The one table of usages: for each usage the schedule names, the pipeline stages, access
//! mask and image layout its kernel uses (`kernels.rs`), so a schedule barrier `from -> to`
//! becomes exactly one `VkImageMemoryBarrier2` / `VkBufferMemoryBarrier2` with `from`'s
//! stages, accesses and layout as its source and `to`'s as its destination.
//!
//! | usage | stages | access | layout | the exercise's kernel |
//! |---|---|---|---|---|
//! | sampled | compute | shader sampled read | shader read-only | `textureLoad` every texel |
//! | storage_read | compute | shader storage read | general | `textureLoad` / array load |
//! | storage_write | compute | shader storage write | general | `textureStore` / array store |
//! | storage_read_write | compute | storage read + write | general | load, fold, store |
//! | color_attachment | colour attachment output | colour attachment write | colour attachment | a full-screen draw |
//! | depth_write | early + late fragment tests | depth read + write | depth attachment | a draw writing `frag_depth`, compare always |
//! | depth_read | early + late fragment tests, fragment shader | depth read | depth read-only | 16 draws at depth k/15, compare equal, counting fragments |
//! | uniform | compute | uniform read | - | loads of a uniform block |
//! | copy_src | copy | transfer read | transfer source | `vkCmdCopyImageToBuffer` / `vkCmdCopyBuffer` to a readback buffer |
//! | copy_dst | copy | transfer write | transfer destination | `vkCmdCopyBufferToImage` / `vkCmdCopyBuffer` from a staging buffer |
//! | present | copy | transfer read | transfer source | the copy a headless presenter makes to read the image back |
//! | vertex, index, indirect | vertex input / draw indirect | their reads | - | not exercised (refused) |
//!
//! `undefined` (a barrier's `from` on first use) is layout `UNDEFINED` with, as its source
//! scope, the stages and accesses of every instance that held the same heap bytes before (its
//! memory predecessors; none for fresh memory): the layout transition must not start before
//! the previous occupant is done with the bytes. `plan.rs` computes those predecessors from
//! the schedule's own offsets.
//!
//! Every kernel is a compute dispatch, a draw or a copy, so the stages above are the ones the
//! kernel's commands really run in: synchronization validation then checks the schedule's
//! barriers against real accesses.

use ash::vk;
use fg_graph::desc::Usage;

/// Stages, accesses and (for images) layout of one usage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scope {
    pub stages: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub layout: vk::ImageLayout,
}

/// The row of the table for `usage`.
pub fn scope(usage: Usage) -> Scope {
    use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
    let (stages, access, layout) = match usage {
        Usage::Sampled => (
            S::COMPUTE_SHADER,
            A::SHADER_SAMPLED_READ,
            L::SHADER_READ_ONLY_OPTIMAL,
        ),
        Usage::StorageRead => (S::COMPUTE_SHADER, A::SHADER_STORAGE_READ, L::GENERAL),
        Usage::StorageWrite => (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE, L::GENERAL),
        Usage::StorageReadWrite => (
            S::COMPUTE_SHADER,
            A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
            L::GENERAL,
        ),
        Usage::ColorAttachment => (
            S::COLOR_ATTACHMENT_OUTPUT,
            A::COLOR_ATTACHMENT_WRITE,
            L::COLOR_ATTACHMENT_OPTIMAL,
        ),
        Usage::DepthWrite => (
            S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS,
            A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
            L::DEPTH_ATTACHMENT_OPTIMAL,
        ),
        Usage::DepthRead => (
            S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS,
            A::DEPTH_STENCIL_ATTACHMENT_READ,
            L::DEPTH_READ_ONLY_OPTIMAL,
        ),
        Usage::Uniform => (S::COMPUTE_SHADER, A::UNIFORM_READ, L::UNDEFINED),
        Usage::Vertex => (
            S::VERTEX_ATTRIBUTE_INPUT,
            A::VERTEX_ATTRIBUTE_READ,
            L::UNDEFINED,
        ),
        Usage::Index => (S::INDEX_INPUT, A::INDEX_READ, L::UNDEFINED),
        Usage::Indirect => (S::DRAW_INDIRECT, A::INDIRECT_COMMAND_READ, L::UNDEFINED),
        Usage::CopySrc | Usage::Present => (S::COPY, A::TRANSFER_READ, L::TRANSFER_SRC_OPTIMAL),
        Usage::CopyDst => (S::COPY, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
    };
    Scope {
        stages,
        access,
        layout,
    }
}

/// Whether the exercise has a kernel for `usage` (vertex, index and indirect reads have none).
pub fn exercised(usage: Usage) -> bool {
    !matches!(usage, Usage::Vertex | Usage::Index | Usage::Indirect)
}

/// The image usage flag a usage needs.
pub fn image_usage(usage: Usage) -> vk::ImageUsageFlags {
    use vk::ImageUsageFlags as U;
    match usage {
        Usage::Sampled => U::SAMPLED,
        Usage::StorageRead | Usage::StorageWrite | Usage::StorageReadWrite => U::STORAGE,
        Usage::ColorAttachment => U::COLOR_ATTACHMENT,
        Usage::DepthWrite | Usage::DepthRead => U::DEPTH_STENCIL_ATTACHMENT,
        Usage::CopySrc | Usage::Present => U::TRANSFER_SRC,
        Usage::CopyDst => U::TRANSFER_DST,
        Usage::Uniform | Usage::Vertex | Usage::Index | Usage::Indirect => U::empty(),
    }
}

/// The buffer usage flag a usage needs.
pub fn buffer_usage(usage: Usage) -> vk::BufferUsageFlags {
    use vk::BufferUsageFlags as U;
    match usage {
        Usage::StorageRead | Usage::StorageWrite | Usage::StorageReadWrite => U::STORAGE_BUFFER,
        Usage::Uniform => U::UNIFORM_BUFFER,
        Usage::Vertex => U::VERTEX_BUFFER,
        Usage::Index => U::INDEX_BUFFER,
        Usage::Indirect => U::INDIRECT_BUFFER,
        Usage::CopySrc | Usage::Present => U::TRANSFER_SRC,
        Usage::CopyDst => U::TRANSFER_DST,
        Usage::Sampled | Usage::ColorAttachment | Usage::DepthWrite | Usage::DepthRead => {
            U::empty()
        }
    }
}

/// The source scope of a barrier from `undefined`: the union of the usages of the instances
/// that held the bytes before (see the module docs).
pub fn undefined_scope(predecessor_usages: impl IntoIterator<Item = Usage>) -> Scope {
    predecessor_usages.into_iter().fold(
        Scope {
            stages: vk::PipelineStageFlags2::NONE,
            access: vk::AccessFlags2::NONE,
            layout: vk::ImageLayout::UNDEFINED,
        },
        |scope, usage| {
            let row = self::scope(usage);
            Scope {
                stages: scope.stages | row.stages,
                access: scope.access | row.access,
                layout: vk::ImageLayout::UNDEFINED,
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use fg_graph::graph::{ALL_USAGES, usage_writes};

    const WRITES: vk::AccessFlags2 = vk::AccessFlags2::from_raw(
        vk::AccessFlags2::SHADER_STORAGE_WRITE.as_raw()
            | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE.as_raw()
            | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE.as_raw()
            | vk::AccessFlags2::TRANSFER_WRITE.as_raw(),
    );

    #[test]
    fn a_usage_writes_in_the_table_exactly_when_the_schedule_says_it_writes() {
        for usage in ALL_USAGES {
            assert_eq!(
                scope(usage).access.intersects(WRITES),
                usage_writes(usage),
                "{usage:?}"
            );
        }
    }

    #[test]
    fn every_usage_has_stages_an_access_and_a_resource_flag() {
        for usage in ALL_USAGES {
            let row = scope(usage);
            assert!(
                !row.stages.is_empty() && !row.access.is_empty(),
                "{usage:?}"
            );
            assert!(
                !image_usage(usage).is_empty() || !buffer_usage(usage).is_empty(),
                "{usage:?}"
            );
        }
    }

    #[test]
    fn image_usages_have_the_layout_their_flag_allows() {
        use vk::ImageLayout as L;
        use vk::ImageUsageFlags as U;
        for usage in ALL_USAGES {
            let allowed = match image_usage(usage) {
                U::SAMPLED => L::SHADER_READ_ONLY_OPTIMAL,
                U::STORAGE => L::GENERAL,
                U::COLOR_ATTACHMENT => L::COLOR_ATTACHMENT_OPTIMAL,
                U::DEPTH_STENCIL_ATTACHMENT => match usage {
                    Usage::DepthRead => L::DEPTH_READ_ONLY_OPTIMAL,
                    _ => L::DEPTH_ATTACHMENT_OPTIMAL,
                },
                U::TRANSFER_SRC => L::TRANSFER_SRC_OPTIMAL,
                U::TRANSFER_DST => L::TRANSFER_DST_OPTIMAL,
                _ => L::UNDEFINED,
            };
            assert_eq!(scope(usage).layout, allowed, "{usage:?}");
        }
    }

    #[test]
    fn undefined_waits_for_exactly_what_held_the_bytes_before() {
        let fresh = undefined_scope([]);
        assert_eq!(fresh.stages, vk::PipelineStageFlags2::NONE);
        assert_eq!(fresh.layout, vk::ImageLayout::UNDEFINED);
        let reused = undefined_scope([Usage::Sampled, Usage::ColorAttachment]);
        assert_eq!(
            reused.stages,
            vk::PipelineStageFlags2::COMPUTE_SHADER
                | vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT
        );
        assert!(
            reused
                .access
                .contains(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
        );
        assert_eq!(reused.layout, vk::ImageLayout::UNDEFINED);
    }
}
