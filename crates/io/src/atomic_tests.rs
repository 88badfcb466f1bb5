use super::*;

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_failed_fill_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.json");
    let err = write_atomic(&out, |w| {
        w.write_all(b"half")?;
        Err(io::Error::other("boom"))
    })
    .unwrap_err();
    assert!(err.to_string().contains("out.json"));
    assert!(!out.exists());
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_good_fill_replaces_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.txt");
    fs::write(&out, "old").unwrap();
    write_bytes_atomic(&out, b"new").unwrap();
    assert_eq!(fs::read_to_string(&out).unwrap(), "new");
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn a_transaction_that_fails_part_way_leaves_every_earlier_file_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.png"), dir.path().join("a.json"));
    fs::write(&a, "old image").unwrap();
    {
        let _tx = begin();
        write_bytes_atomic(&a, b"new image").unwrap();
        // The second output cannot be written: its folder does not exist.
        assert!(write_bytes_atomic(&dir.path().join("nodir/b.exr"), b"x").is_err());
        // Dropped without commit.
    }
    assert_eq!(fs::read_to_string(&a).unwrap(), "old image");
    assert!(!b.exists());
    assert_eq!(names(dir.path()), ["a.png"]);
}

#[test]
fn a_committed_transaction_renames_its_outputs_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("seen.json"), dir.path().join("seen.png"));
    let tx = begin();
    write_bytes_atomic(&a, b"settings").unwrap();
    write_bytes_atomic(&b, b"first").unwrap();
    write_bytes_atomic(&b, b"image").unwrap();
    // Staged: nothing at the destinations yet.
    assert!(!a.exists() && !b.exists());
    tx.commit().unwrap();
    assert_eq!(fs::read_to_string(&a).unwrap(), "settings");
    assert_eq!(fs::read_to_string(&b).unwrap(), "image");
    assert_eq!(names(dir.path()), ["seen.json", "seen.png"]);
}

#[test]
fn a_failed_sidecar_rename_keeps_the_older_image() {
    // Regression: `mkdir o.json; vsi render ... -o o.png` deleted an older o.png.
    let dir = tempfile::tempdir().unwrap();
    let (png, json) = (dir.path().join("o.png"), dir.path().join("o.json"));
    fs::write(&png, "OLD").unwrap();
    fs::create_dir(&json).unwrap();
    let tx = begin();
    write_bytes_atomic(&json, b"{}").unwrap();
    write_bytes_atomic(&png, b"NEW").unwrap();
    assert!(tx.commit().is_err());
    assert_eq!(fs::read_to_string(&png).unwrap(), "OLD");
    assert_eq!(names(dir.path()), ["o.json", "o.png"]);
}

#[test]
fn temporary_files_of_ended_processes_are_swept_and_live_ones_kept() {
    let dir = tempfile::tempdir().unwrap();
    // No process has pid u32::MAX - 1; this one is alive.
    let dead = dir.path().join(format!(".x.png.{}.tmp", u32::MAX - 1));
    let live = dir
        .path()
        .join(format!(".y.png.{}.tmp", std::process::id()));
    let other = dir.path().join(".hidden.tmp");
    for p in [&dead, &live, &other] {
        fs::write(p, "x").unwrap();
    }
    write_bytes_atomic(&dir.path().join("z.txt"), b"z").unwrap();
    assert!(!dead.exists());
    assert!(live.exists() && other.exists());
    assert_eq!(temp_owner(".a.b.12.tmp"), Some(12));
    assert_eq!(temp_owner("..12.tmp"), None);
    assert_eq!(temp_owner(".a.tmp"), None);
}

/// Regression (the server's twenty concurrent renders, one answered "cannot write in folder:
/// No such file or directory"): threads checking the same output at once each use a probe of
/// their own, and leave nothing behind.
#[test]
fn checks_of_one_output_from_many_threads_at_once_all_pass() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("picture.png");
    std::thread::scope(|s| {
        for _ in 0..16 {
            s.spawn(|| {
                for _ in 0..200 {
                    check_writable(&out).unwrap();
                }
            });
        }
    });
    assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
    // A probe's name ends in this process's id, as the sweep of dead processes' files reads.
    let probe = format!(".picture.png-probe0.{}.tmp", std::process::id());
    assert_eq!(temp_owner(&probe), Some(std::process::id()));
}
