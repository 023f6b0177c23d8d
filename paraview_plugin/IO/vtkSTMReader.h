/**
 * @class   vtkSTMReader
 * @brief   Reads a libstm (.stm) deforming mesh animation as a temporal
 *          vtkUnstructuredGrid.
 *
 * The reader has no input.  RequestInformation opens the file with libstm's
 * decoder and publishes the frame times as TIME_STEPS and TIME_RANGE.  RequestData
 * picks the frame nearest to UPDATE_TIME_STEP, decodes it straight into the array of
 * the output's vtkPoints and sets DATA_TIME_STEP.  The points are double (VTK_DOUBLE,
 * stm_decoder_read_frames_f64) when the file records float64 input
 * (stm_decoder_input_precision() == 64), float (VTK_FLOAT) otherwise.
 *
 * What does not change with time is kept between time steps: the open decoder
 * (which itself keeps the last decoded segment, so stepping inside one segment does
 * not inflate it again), the cells (shared by every output, never copied) and the
 * group labels of the current segment.
 *
 * Output arrays:
 *  - point data "stm_group" (int): the vertex group (0-based) of each vertex in the
 *    temporal segment of the current frame, to colour the segmentation;
 *  - field data "stm_segment", "stm_segment_case" (0 = fixed block, 1..4 = the
 *    paper's cases I..IV), "stm_num_groups" and "stm_frame" (one int each);
 *  - field data of what the encoder achieved, as the file records it (format 1.2,
 *    stm_decoder_stats for the whole file, stm_decoder_segment_stats for the segment
 *    of the frame): "STM_stats_recorded" (int, 1 if every segment has a record, 0 for
 *    older files, which then have none of the others), "STM_KG_percent",
 *    "STM_max_error", "STM_motion_percent", "STM_STED" (double; NaN where undefined:
 *    STED of files of 0.3.0 and of meshes without edges), "STM_missed_targets" (int,
 *    the STM_MISSED_* bits: 1 KG, 2 motion, 4 error bound, 8 STED; 0 = every promise
 *    kept), and the same five for the segment as "STM_segment_KG_percent",
 *    "STM_segment_max_error", "STM_segment_motion_percent", "STM_segment_STED",
 *    "STM_segment_missed_targets"; "STM_input_precision" (int, 32 or 64).  The whole
 *    file's figures are read once per file, at the first RequestData (it reads every
 *    segment chunk, decodes none).
 *
 * Arrays of the file (format 1.3): every point and cell array the file holds is
 * offered through PointDataArraySelection and CellDataArraySelection (the names are
 * known after UpdateInformation(); every array is enabled by default, as VTK's
 * readers do), and only the enabled ones are decoded.  Each keeps its name, dtype
 * (int8..uint64 as vtkTypeInt8Array..vtkTypeUInt64Array, float32 as vtkFloatArray,
 * float64 as vtkDoubleArray) and components.  A static array is decoded once and
 * shared by the outputs of every time step; a time-varying one is decoded at the
 * frame of the request.  Field data per enabled array, with ASSOC "point" or "cell":
 * "STM_ASSOC_NAME_bound" (double, the absolute bound it was coded with, 0 = exact),
 * "STM_ASSOC_NAME_max_error" (double, the largest error the encoder measured) and
 * "STM_ASSOC_NAME_bytes" (vtkTypeInt64, the bytes of its coded values).
 *
 * Pieces (a parallel run): UPDATE_PIECE_NUMBER of UPDATE_NUMBER_OF_PIECES gets a
 * disjoint share of the cells (recursive coordinate bisection of their centroids in
 * frame 0, balanced within one cell per level), the points they use, the ghost cells
 * of UPDATE_NUMBER_OF_GHOST_LEVELS, "GlobalPointIds" and "GlobalCellIds" (the serial
 * ids, set as global ids) and vtkGhostType arrays (DUPLICATEPOINT on points another
 * piece owns, DUPLICATECELL on ghost cells); docs/paraview.md.  A piece carries its
 * share of every enabled array: point arrays for its points, cell arrays for its
 * cells, ghosts included.
 *
 * Errors (missing file, not a .stm file, corrupt data) go through vtkErrorMacro and
 * make the request fail.  A file cut short (no index: a crashed encoder) is read with
 * a warning and shows its complete frames.
 */
#ifndef vtkSTMReader_h
#define vtkSTMReader_h

#include "vtkIOSTMModule.h" // For export macro
#include "vtkUnstructuredGridAlgorithm.h"

#include <string>
#include <vector>

class vtkDataArraySelection;
class vtkUnstructuredGrid;

class VTKIOSTM_EXPORT vtkSTMReader : public vtkUnstructuredGridAlgorithm
{
public:
  static vtkSTMReader* New();
  vtkTypeMacro(vtkSTMReader, vtkUnstructuredGridAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The .stm file to read, or a .pstm index of a partitioned dataset (docs/format.md,
  /// "Partitioned datasets"): its parts are read as one dataset, each rank of a
  /// parallel run opening only the parts it is given (docs/paraview.md).
  void SetFileName(const char* name);
  vtkGetStringMacro(FileName);
  ///@}

  /// 1 if the file starts with the .stm magic bytes, or is a .pstm index (its first
  /// record "pstm <version>"), else 0 (ParaView's reader factory calls it after
  /// matching the extension).
  int CanReadFile(const char* name);

  ///@{
  /// Facts of the open file (valid after UpdateInformation()).
  vtkIdType GetNumberOfFrames() const;
  vtkIdType GetNumberOfVertices() const;
  vtkIdType GetNumberOfSegments() const;
  bool GetIsTruncated() const;
  /// 64 if the file records float64 input (double output points), else 32.
  int GetInputPrecision() const;
  /// The cells the file's header records (0 for a point cloud, which reads as one
  /// VTK_VERTEX per point); for a .pstm index, the sum over its parts.
  vtkIdType GetNumberOfFileCells() const;
  /// 1 when the file is a .pstm index of a partitioned dataset (after
  /// UpdateInformation()), 0 for a single .stm file.
  int GetIsPartitioned() const;
  /// Parts of a .pstm index (0 for a single file).
  int GetNumberOfParts() const;
  ///@}

#ifndef __VTK_WRAP__
  /// The frame times, and the arrays of the file as one line per array
  /// ("association name dtype xcomponents"): the parts of a .pstm index must agree.
  const std::vector<double>& GetTimes() const;
  std::string GetArraySignature() const;
#endif

  ///@{
  /// Point and cell array selection (the file's arrays, after UpdateInformation();
  /// all enabled by default).  Status 1 = decode and output the array, 0 = leave it
  /// out.  Changing a status re-executes the reader without reopening the file.
  vtkDataArraySelection* GetPointDataArraySelection() { return this->PointDataArraySelection; }
  vtkDataArraySelection* GetCellDataArraySelection() { return this->CellDataArraySelection; }
  int GetNumberOfPointArrays();
  const char* GetPointArrayName(int index);
  int GetPointArrayStatus(const char* name);
  void SetPointArrayStatus(const char* name, int status);
  int GetNumberOfCellArrays();
  const char* GetCellArrayName(int index);
  int GetCellArrayStatus(const char* name);
  void SetCellArrayStatus(const char* name, int status);
  ///@}

  ///@{
  /// Worker threads of the decoder (stm_decoder_set_threads; default 1, at least 1):
  /// with more, a segment's vertex groups decode in parallel and a time step of a
  /// large mesh (32768 vertices or more) is reconstructed in slices on several
  /// threads.  The points are the same bit for bit.  Takes effect at the next update.
  void SetDecoderThreads(int threads);
  vtkGetMacro(DecoderThreads, int);
  ///@}

  ///@{
  /// Vertex groups the decoder decoded and skipped since the file was opened
  /// (stm_decoder_group_counts): a piece request decodes only the groups of its
  /// points, so a rank's share shows here.  0 before the first update.
  vtkIdType GetDecodedGroups();
  vtkIdType GetSkippedGroups();
  ///@}

  /// The frame index that RequestData chose last (-1 before the first).
  vtkGetMacro(CurrentFrame, vtkIdType);

protected:
  vtkSTMReader();
  ~vtkSTMReader() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  char* FileName = nullptr;
  vtkIdType CurrentFrame = -1;
  int DecoderThreads = 1;
  vtkDataArraySelection* PointDataArraySelection;
  vtkDataArraySelection* CellDataArraySelection;

private:
  vtkSTMReader(const vtkSTMReader&) = delete;
  void operator=(const vtkSTMReader&) = delete;

  // RequestData of a .pstm index (vtkSTMPartitionedData does the work).
  int RequestPartitioned(vtkInformation* outInfo, vtkUnstructuredGrid* output);

  struct Internals;
  Internals* Internal;
};

#endif
