// A test hook: with CYCLO_TEST_DISK_FULL_AFTER=BYTES in the environment, every database
// write of the process past BYTES fails as on a full disk (db/fault_vfs.cpp).
#pragma once

namespace cyclo::sql {

// Installs the fault VFS once, when the variable is set; does nothing otherwise.
void install_fault_vfs_if_asked();

}  // namespace cyclo::sql
