//! The `penumbra` binary: the previewer with no arguments, subcommands for headless work.

mod cli;

use clap::Parser;
use cli::Command;

/// glibc's malloc raises its mmap threshold each time a large block is freed (up to 32 MB), so
/// a big scene's loading and build temporaries would afterwards be carved from the heap and
/// stay resident after they are freed: a fixed threshold keeps every large buffer an mmap of
/// its own, returned when dropped.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune_allocator() {
    // SAFETY: mallopt only sets an allocator parameter; called first thing in main, before any
    // other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 10);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn tune_allocator() {}

/// The system allocator, with large buffers (a big scene's triangles, BVH and build
/// temporaries) advised onto transparent huge pages: each is an mmap of its own (see
/// [`tune_allocator`]) that is written once right after it is made, so on 4 KB pages each
/// buffer costs a page fault per 4 KB (the README's *Huge pages* has the figures).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
mod huge_pages {
    use std::alloc::{GlobalAlloc, Layout, System};

    /// Buffers from this size on are placed on huge-page boundaries and advised.
    const MIN: usize = 1 << 20;
    /// The huge page size.
    const HUGE: usize = 2 << 20;

    pub struct Allocator;

    /// The layout a buffer of `l` is allocated with: huge-page aligned from [`MIN`] on, so
    /// that every whole 2 MB of it can be one huge page (the extra alignment costs address
    /// space, not memory).
    fn layout(l: Layout) -> Layout {
        if l.size() >= MIN {
            Layout::from_size_align(l.size(), l.align().max(HUGE)).unwrap_or(l)
        } else {
            l
        }
    }

    fn advise(p: *mut u8, len: usize) {
        if p.is_null() || len < MIN {
            return;
        }
        let page = 4096;
        let start = (p as usize).next_multiple_of(page);
        let end = (p as usize + len).next_multiple_of(page);
        if end > start {
            // SAFETY: the range is the allocation just made, rounded out to whole pages of
            // its own mapping; MADV_HUGEPAGE only sets a flag on the mapping (no data
            // changes), and a failure just leaves small pages.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }

    // SAFETY: every block is allocated by `System` and freed by glibc's `free` (which
    // `System.dealloc` calls for every layout, and which needs no size: a block shrunk in place
    // is freed whole); `advise` never touches the memory.
    unsafe impl GlobalAlloc for Allocator {
        unsafe fn alloc(&self, l: Layout) -> *mut u8 {
            let p = unsafe { System.alloc(layout(l)) };
            advise(p, l.size());
            p
        }
        unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
            let p = unsafe { System.alloc_zeroed(layout(l)) };
            advise(p, l.size());
            p
        }
        unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
            unsafe { System.dealloc(p, layout(l)) }
        }
        unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
            if l.size() < MIN && new < MIN {
                return unsafe { System.realloc(p, l, new) };
            }
            if new <= l.size() {
                // A huge-page block shrinks in place (`shrink_to_fit` of a big buffer would
                // otherwise hold two copies at once); glibc's `free` takes it whatever size
                // it is later freed with.
                return p;
            }
            // Across or above the threshold the alignment differs: a new block and a copy.
            let Ok(nl) = Layout::from_size_align(new, l.align()) else {
                return std::ptr::null_mut();
            };
            let q = unsafe { self.alloc(nl) };
            if !q.is_null() {
                // SAFETY: both blocks hold at least min(old, new) bytes and do not overlap.
                unsafe {
                    std::ptr::copy_nonoverlapping(p, q, l.size().min(new));
                    self.dealloc(p, l);
                }
            }
            q
        }
    }
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[global_allocator]
static ALLOCATOR: huge_pages::Allocator = huge_pages::Allocator;

fn main() {
    tune_allocator();
    let args = cli::Cli::parse();
    let result = match &args.command {
        Some(Command::Render(a)) => cli::render::render(a),
        Some(Command::Recolor(a)) => cli::recolor::recolor(a),
        Some(Command::Compare(a)) => cli::compare::compare(a),
        Some(Command::Bench(a)) => cli::bench::bench(a),
        Some(Command::Stress(a)) => cli::stress::stress(a),
        Some(Command::Scenes(a)) => cli::scenes::scenes(a),
        Some(Command::View { scene }) => open_viewer(Some(scene.clone())),
        None => open_viewer(None),
    };
    if let Err(e) = result {
        eprintln!("penumbra: error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(feature = "gui")]
fn open_viewer(scene: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    penumbra::app::run(scene)
}

#[cfg(not(feature = "gui"))]
fn open_viewer(scene: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    // Built without the `gui` feature: say so instead of pretending.
    let _ = scene;
    use clap::CommandFactory;
    cli::Cli::command().print_help()?;
    println!(
        "\n\nThis build has no previewer window (feature `gui` is off); use `penumbra render`."
    );
    Ok(())
}
