//! The messages as iceoryx2 payloads.
//!
//! The core's messages ([`swarmshow_core::msg`]) are plain `#[repr(C)]` `Copy` data
//! with no pointers, but the core knows nothing of iceoryx2. [`Wire`] is the transparent
//! wrapper the process layout sends: same size, alignment and bytes as the message, and
//! declared zero-copy here under the message's stable type name (`swarmshow::Share`,
//! ...), which iceoryx2 compares, with the size and alignment, when a process opens a
//! service another one created.

use iceoryx2::prelude::ZeroCopySend;
use swarmshow_core::msg::{Command, SensorFrame, Share};

/// A message as it lies in shared memory.
#[derive(Debug, Clone, Copy)]
#[repr(transparent)]
pub struct Wire<T>(pub T);

impl<T> std::ops::Deref for Wire<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

/// Declares `Wire<$t>` zero-copy under the type name `$name`.
macro_rules! zero_copy {
    ($($t:ty => $name:literal),* $(,)?) => {$(
        // SAFETY: `$t` is `#[repr(C)]`, `Copy`, of fixed size, and holds no pointer or
        // reference (numbers, fixed arrays and nested structs of the same kind only:
        // `swarmshow_core::msg`), so its bytes mean the same in every process;
        // `Wire` is `#[repr(transparent)]` over it.
        unsafe impl ZeroCopySend for Wire<$t> {
            unsafe fn type_name() -> &'static str {
                $name
            }
        }
    )*};
}

zero_copy! {
    SensorFrame => "swarmshow::SensorFrame",
    Share => "swarmshow::Share",
    Command => "swarmshow::Command",
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wire_message_has_the_layout_of_its_message() {
        fn same<T>() {
            assert_eq!(size_of::<Wire<T>>(), size_of::<T>());
            assert_eq!(align_of::<Wire<T>>(), align_of::<T>());
        }
        same::<SensorFrame>();
        same::<Share>();
        same::<Command>();
        // SAFETY: only reads the name.
        assert_eq!(
            unsafe { <Wire<Share> as ZeroCopySend>::type_name() },
            "swarmshow::Share"
        );
    }
}
