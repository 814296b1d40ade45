//! The counting allocator counts: the FMU crates' allocation tests report 0, which means
//! something only if a real allocation shows as 1.

use fmi_export_testkit::alloc::{Counting, allocations, assert_counting_installed, counted};

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn the_counter_sees_allocations_and_only_while_counting() {
    assert_counting_installed();
    let before = allocations();
    let v = counted(|| vec![1u8; 100]);
    assert_eq!(v.len(), 100);
    assert_eq!(allocations() - before, 1);
    let w = std::hint::black_box(vec![2u8; 100]);
    assert_eq!(w.len(), 100);
    assert_eq!(allocations() - before, 1, "not counted outside `counted`");
    let mut g = counted(|| Vec::<u64>::with_capacity(1));
    counted(|| g.extend([1, 2, 3, 4, 5]));
    assert_eq!(allocations() - before, 3, "a realloc counts");
}
