/* hdfio.h -- foldwing-cosim's own STUB of the part of Fluent's hdfio.h API that motion.c uses.
 *
 * NOT an Ansys header and not a copy of one: the two function names are those public UDFs
 * call from DEFINE_RW_HDF_FILE to keep user data in CFF (.dat.h5) files
 * (huarkiou/FLUENT-UDF apps/FIV-FIR.c); the argument lists here are ours
 * (file name, dataset path, data, number of reals) and must be confirmed by the first
 * compilation in Fluent (a mismatch is a compile error, before any time step runs).
 * The test harness (tests/fluent/harness.c) implements them with a text file per data file
 * (hex floats, exact), one block per dataset.
 */
#ifndef FOLDWING_STUB_HDFIO_H
#define FOLDWING_STUB_HDFIO_H

#include <stddef.h>

/* write n reals as the dataset `path` of the (CFF) data file being written */
void Write_Complete_User_Dataset(char *filename, const char *path, real *data, size_t n);
/* read the dataset `path` (n reals) of the data file being read; leaves data as it is when
 * the dataset is missing */
void Read_Complete_User_Dataset(char *filename, const char *path, real *data, size_t n);

#endif /* FOLDWING_STUB_HDFIO_H */
