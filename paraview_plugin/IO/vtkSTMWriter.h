/**
 * @class   vtkSTMWriter
 * @brief   Writes a temporal vtkPointSet (unstructured grid, polydata) with fixed
 *          connectivity as a libstm (.stm) animation.
 *
 * With WriteAllTimeSteps on (the default) the writer walks every time step of its
 * input (TIME_STEPS), asking the pipeline for one step at a time and streaming each
 * frame into libstm's encoder, so memory stays bounded by the encoder's block, not
 * by the sequence.  The cells of the first step are the mesh; a later step whose
 * cells differ stops the write with an error naming the step, and no file is left.
 * An input without time steps is written as one frame.
 *
 * Points keep their data type: float (VTK_FLOAT) points are pushed with
 * stm_encoder_push_frames, double (VTK_DOUBLE) points with stm_encoder_push_frames_f64
 * without a round trip through float, so that a body far from the origin keeps its
 * precision (libstm codes it relative to an origin taken from the first frame, and
 * the file records float64 input, which vtkSTMReader gives back as double points).
 * Points of any other type are converted to double.
 *
 * Promises: when stm_encoder_finish returns STM_WARNING_TARGET_MISSED (the file is
 * complete and valid but misses a target (KG, motion, STED, vertex normals) or the
 * error bound), Write()
 * reports it with vtkErrorMacro, libstm's detail text included, and returns 0; the
 * file is left in place for inspection.  With AcceptMissedTarget on, the same text is
 * a vtkWarningMacro and Write() returns 1.  Either way LastMissedTargets holds the
 * STM_MISSED_* bits and LastKGPercent, LastMaxError and LastMotionPercent what the
 * encoder achieved (stm_encoder_stats).
 *
 * Under MPI (a vtkMultiProcessController with more than one process) each rank asks
 * for its piece.  To a FileName ending in .stm, rank 0 gathers and merges the pieces
 * of every step (by their global point ids when they have them, ghost cells left out)
 * and writes the one file, and broadcasts the outcome: every rank's Write() returns
 * the same.
 *
 * To a FileName ending in .pstm (a partitioned dataset, docs/format.md "Partitioned
 * datasets"), every rank with a non-empty piece encodes it to its own part,
 * STEM/STEM_RANK.stm beside the index, in parallel, and rank 0 writes the index last
 * (through a temporary file and a rename).  The ranks agree first, in a pass over the
 * time steps that encodes nothing, on what makes the parts one dataset: the same
 * arrays (named if not), one reference extent (the bounding-box diagonal of every
 * piece over every step, unless ReferenceExtent is set) and each float array's range
 * over every piece and step, so that MaxErrorRel and ArrayErrorRel mean the same on
 * every part.  The pieces' global point ids (point data GlobalIds), when every
 * non-empty piece has them, are stored as the static point array
 * stm_global_point_ids; without them a warning says that the parts' boundary points
 * will read back duplicated.  After every step the ranks agree on the outcome, so a
 * failure on one rank stops all; a failed write removes every part and leaves no
 * index.  The figures (LastKGPercent, LastMaxError, LastMotionPercent) are the worst
 * part's, LastMissedTargets the union of every part's, and the stored arrays' bytes
 * the sum over the parts.  Without MPI a .pstm is one part.
 *
 * Point and cell arrays (format 1.3): every array of the input is stored, in its
 * dtype (8- to 64-bit integers, float32, float64; char as int8, vtkIdType and long as
 * int64) with its components (1 to 9), at every time step; exactly by default, float
 * arrays within ArrayErrorRel of their first step's range when that is set.  Cell
 * arrays follow the cells (their order is kept; voxels and pixels are stored as
 * hexahedra and quads with their points reordered, not the cells).  An array that
 * cannot be stored (string, bit or other non-numeric arrays, more than 9
 * components, an unnamed or duplicate name, an array missing in a later step or
 * changing its type or components) fails the write with a message naming it and
 * what to do; DropArrayNames leaves named arrays out, DropArrays every array.
 *
 * The codec parameters mirror stm.h's STM_PARAM_*: Codec, Mode, TargetKG,
 * TargetMotion, TargetSTED, TargetNormal, TargetNormalP95, MaxError, MaxErrorRel,
 * ReferenceExtent (the trajectory codec, codec 3),
 * Omega and QuantBits (the paper codecs 1 and 2), BlockFrames, Groups, GammaMax.
 * Defaults are libstm's (stm_param_bounds), so the writer and the stm tool write the
 * same file: the trajectory codec in long blocks at libstm's visual default (STED,
 * vertex normals and KG checked on every segment; stm.h).
 *
 * MaxErrorRel is passed as STM_PARAM_MAX_ERROR_REL and ReferenceExtent as
 * STM_PARAM_REFERENCE_EXTENT: the bound is MaxErrorRel times ReferenceExtent when that
 * is set (pvd2stm sets the diagonal of the whole series, as the stm tool does), else
 * times the bounding-box diagonal of the first time step, because a streaming writer
 * does not see the later steps before it encodes the first ones.
 */
#ifndef vtkSTMWriter_h
#define vtkSTMWriter_h

#include "vtkIOSTMModule.h" // For export macro
#include "vtkWriter.h"

#include <string> // For CollectArrays

class vtkPointSet;

class VTKIOSTM_EXPORT vtkSTMWriter : public vtkWriter
{
public:
  static vtkSTMWriter* New();
  vtkTypeMacro(vtkSTMWriter, vtkWriter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The .stm file to write (libstm writes a temporary FILE.XXXXXXXX.partial and
  /// renames it at the end), or a .pstm index of one part per rank (see above).
  vtkSetStringMacro(FileName);
  vtkGetStringMacro(FileName);
  ///@}

  ///@{
  /// Payload codec (STM_PARAM_CODEC): 3 = the trajectory codec (default), 1 = the paper's
  /// PCA storage (float32, or quantized with QuantBits > 0), 2 = quantized PCA.
  vtkSetClampMacro(Codec, int, 1, 3);
  vtkGetMacro(Codec, int);
  ///@}

  ///@{
  /// Segmentation (STM_PARAM_MODE): 2 = long fixed blocks, one vertex group (default,
  /// what the trajectory codec wants), 1 = the paper's adaptive segmentation, 0 = fixed
  /// blocks of BlockFrames frames.
  vtkSetClampMacro(Mode, int, 0, 2);
  vtkGetMacro(Mode, int);
  ///@}

  ///@{
  /// Codec 3: target KG error in percent (STM_PARAM_TARGET_KG); used when TargetSTED,
  /// MaxError and MaxErrorRel are 0.  0 (the default) = libstm's visual default (stm.h:
  /// STED 0.01, vertex normals 1 degree mean and 3 at the 95th percentile, KG 0.5 %).
  vtkSetMacro(TargetKG, double);
  vtkGetMacro(TargetKG, double);
  ///@}

  ///@{
  /// Codec 3 with TargetKG or the visual default: motion target in percent (STM_PARAM_TARGET_MOTION, default
  /// 5): the RMS error of the displacement from the first frame within this fraction of
  /// the RMS displacement; 0 = off.
  vtkSetMacro(TargetMotion, double);
  vtkGetMacro(TargetMotion, double);
  ///@}

  ///@{
  /// Codec 3: target STED of every segment, a fraction (STM_PARAM_TARGET_STED); 0 =
  /// off (default).  Takes precedence over TargetKG.
  vtkSetMacro(TargetSTED, double);
  vtkGetMacro(TargetSTED, double);
  ///@}

  ///@{
  /// Codec 3: mean and 95th-percentile vertex-normal error of every segment in degrees
  /// (STM_PARAM_TARGET_NORMAL, STM_PARAM_TARGET_NORMAL_P95); 0 = the visual default's
  /// (1 and 3), or off beside TargetKG or TargetSTED.  Default 0.
  vtkSetMacro(TargetNormal, double);
  vtkGetMacro(TargetNormal, double);
  vtkSetMacro(TargetNormalP95, double);
  vtkGetMacro(TargetNormalP95, double);
  ///@}

  ///@{
  /// Let the file reorder the points and cells for the smallest connectivity
  /// (STM_PARAM_REORDER): 0 = keep the input's order (default); 1 = reorder (a mesh of
  /// triangles then costs about 2 bits per triangle); 2 = reorder and store the input
  /// ids as the point array stm_original_point_ids (and stm_original_cell_ids).  A file
  /// read back has its points and cells in the file's order.
  vtkSetClampMacro(Reorder, int, 0, 2);
  vtkGetMacro(Reorder, int);
  ///@}

  ///@{
  /// Codec 3: every decoded coordinate within this absolute distance of the input
  /// (STM_PARAM_MAX_ERROR); 0 = off (default).  Wins over MaxErrorRel.
  vtkSetMacro(MaxError, double);
  vtkGetMacro(MaxError, double);
  ///@}

  ///@{
  /// Codec 3: the same bound relative to ReferenceExtent, or to the bounding-box
  /// diagonal of the first time step when that is 0 (STM_PARAM_MAX_ERROR_REL, see the
  /// class comment), in [0, 1]; 0 = off (default).
  vtkSetMacro(MaxErrorRel, double);
  vtkGetMacro(MaxErrorRel, double);
  ///@}

  ///@{
  /// Codec 3: the length MaxErrorRel is relative to, in the units of the points
  /// (STM_PARAM_REFERENCE_EXTENT), typically the diagonal of the whole series' bounding
  /// box; 0 = the first time step's diagonal (default).
  vtkSetMacro(ReferenceExtent, double);
  vtkGetMacro(ReferenceExtent, double);
  ///@}

  ///@{
  /// Codecs 1 and 2: omega, information persistence rate of each PCA, in (0, 1]
  /// (STM_PARAM_OMEGA).  Ignored by the trajectory codec.
  vtkSetClampMacro(Omega, double, 1e-6, 1.0);
  vtkGetMacro(Omega, double);
  ///@}

  ///@{
  /// Codecs 1 and 2: 0 = float32 payload, 8..24 = uniform quantization bits
  /// (STM_PARAM_QUANT_BITS).  Ignored by the trajectory codec.
  vtkSetMacro(QuantBits, int);
  vtkGetMacro(QuantBits, int);
  ///@}

  ///@{
  /// Frames per block in fixed mode (STM_PARAM_BLOCK_FRAMES).
  vtkSetMacro(BlockFrames, int);
  vtkGetMacro(BlockFrames, int);
  ///@}

  ///@{
  /// N_g, maximal number of vertex groups (STM_PARAM_GROUPS).
  vtkSetMacro(Groups, int);
  vtkGetMacro(Groups, int);
  ///@}

  ///@{
  /// gamma_max, longest temporal segment (STM_PARAM_GAMMA_MAX).
  vtkSetMacro(GammaMax, int);
  vtkGetMacro(GammaMax, int);
  ///@}

  ///@{
  /// Write every time step of the input (default), or only the current one.
  vtkSetMacro(WriteAllTimeSteps, vtkTypeBool);
  vtkGetMacro(WriteAllTimeSteps, vtkTypeBool);
  vtkBooleanMacro(WriteAllTimeSteps, vtkTypeBool);
  ///@}

  ///@{
  /// Off (default): a file that misses a promise (STM_WARNING_TARGET_MISSED) is an
  /// error and Write() returns 0 (the complete file is kept).  On: a warning, and
  /// Write() returns 1.
  vtkSetMacro(AcceptMissedTarget, vtkTypeBool);
  vtkGetMacro(AcceptMissedTarget, vtkTypeBool);
  vtkBooleanMacro(AcceptMissedTarget, vtkTypeBool);
  ///@}

  ///@{
  /// Off (default): every point and cell array is stored (see the class comment).
  /// On: no array is stored, with a warning that names them.  The reader's own
  /// "stm_group" and VTK's "vtkGhostType" are never stored.
  vtkSetMacro(DropArrays, vtkTypeBool);
  vtkGetMacro(DropArrays, vtkTypeBool);
  vtkBooleanMacro(DropArrays, vtkTypeBool);
  ///@}

  ///@{
  /// Comma-separated names of point or cell arrays to leave out (with a warning that
  /// names them); a name that time step 0 has neither as a point nor as a cell array
  /// fails the write.  Empty (default): none.
  vtkSetStringMacro(DropArrayNames);
  vtkGetStringMacro(DropArrayNames);
  ///@}

  ///@{
  /// Float and double arrays: 0 (default) = stored exactly, bit for bit; X > 0 =
  /// every decoded value within X times the array's range (largest minus smallest
  /// value over every component) in the first time step written, which libstm
  /// guarantees on every value (stm_encoder_set_array_bound).  Integer arrays are
  /// always exact.
  vtkSetClampMacro(ArrayErrorRel, double, 0.0, 1.0);
  vtkGetMacro(ArrayErrorRel, double);
  ///@}

  ///@{
  /// Float and double arrays: 0 (default) = no target; X > 0 = a target RMS error of X
  /// times the array's range (as for ArrayErrorRel: its first step's, or the series'
  /// with ArrayRangeOfAllSteps) on every segment, for which libstm chooses the coarsest
  /// grid that meets it (stm_encoder_set_array_target_rms).  With ArrayErrorRel or
  /// ArrayBounds both hold; an array ArrayBounds makes exact (NAME=0) stays exact.
  vtkSetClampMacro(ArrayRmsRel, double, 0.0, 1.0);
  vtkGetMacro(ArrayRmsRel, double);
  ///@}

  ///@{
  /// Per-array relative bounds overriding ArrayErrorRel, "NAME=REL,NAME=REL" (REL in
  /// [0, 1]; 0 = exact), as pvd2stm's --array-bound; naming an array that is not
  /// stored, or an integer array, fails the write.  Empty (default): none.
  vtkSetStringMacro(ArrayBounds);
  vtkGetStringMacro(ArrayBounds);
  ///@}

  ///@{
  /// Per-array RMS targets overriding ArrayRmsRel, "NAME=REL,NAME=REL" (REL in [0, 1];
  /// 0 = no target for that array), as pvd2stm's --array-rms; naming an array that is
  /// not stored, or an integer array, fails the write.  Empty (default): none.
  vtkSetStringMacro(ArrayRmsTargets);
  vtkGetStringMacro(ArrayRmsTargets);
  ///@}

  ///@{
  /// Off (default): ArrayErrorRel, ArrayBounds and ArrayRmsRel are relative to each array's range
  /// in the first time step.  On: the writer first reads every time step once to
  /// measure each float array's range over the whole series (finite values, every
  /// component), and the bounds are relative to that, as pvd2stm's are; the input is
  /// then read twice.
  vtkSetMacro(ArrayRangeOfAllSteps, vtkTypeBool);
  vtkGetMacro(ArrayRangeOfAllSteps, vtkTypeBool);
  vtkBooleanMacro(ArrayRangeOfAllSteps, vtkTypeBool);
  ///@}

  ///@{
  /// Off (default): every array is stored at every time step.  On: the writer first
  /// reads every time step once, and an array whose values are the same, byte for
  /// byte, at every step is stored once (STM_ARRAY_STATIC; the reader then decodes
  /// it once and gives it at every step); the input is read twice.
  vtkSetMacro(DetectStaticArrays, vtkTypeBool);
  vtkGetMacro(DetectStaticArrays, vtkTypeBool);
  vtkBooleanMacro(DetectStaticArrays, vtkTypeBool);
  ///@}

  /// Write every time step (or the current one) to FileName; 1 on success, 0 (with
  /// a vtkErrorMacro message) on failure: no file is left, except a complete file
  /// that misses a promise while AcceptMissedTarget is off.
  int Write() override;

  /// Frames written by the last successful Write().
  vtkGetMacro(FramesWritten, vtkIdType);

  ///@{
  /// The outcome of the last Write(), for scripts (ParaView's SaveData ignores a
  /// writer's failure): LastWriteOK is 1 when it returned 1, 0 when it failed, -1
  /// before any Write(); LastWriteError holds the errors it reported, one per line
  /// (empty on success). The plugin's proxy exposes both as information properties.
  vtkGetMacro(LastWriteOK, int);
  const char* GetLastWriteError() const;
  ///@}

  ///@{
  /// What the last Write() that finished a file achieved (stm_encoder_stats): KG error
  /// in percent, largest coordinate error, motion error in percent (NaN when not
  /// defined or before a file is finished), and the STM_MISSED_* bits (1 KG, 2 motion,
  /// 4 error bound, 8 STED; 0 = every promise kept).
  vtkGetMacro(LastKGPercent, double);
  vtkGetMacro(LastMaxError, double);
  vtkGetMacro(LastMotionPercent, double);
  vtkGetMacro(LastMissedTargets, int);
  ///@}

  ///@{
  /// The arrays the last Write() that finished a file stored (on rank 0 under MPI),
  /// in the file's order, with what stm_encoder_array_stats says: association (0
  /// point, 1 cell), name, the absolute bound (0 = exact), the largest error
  /// measured, the bytes of their coded values; and all of it as one line per array.
  int GetNumberOfStoredArrays() const;
  int GetStoredArrayAssociation(int i) const;
  const char* GetStoredArrayName(int i) const;
  double GetStoredArrayBound(int i) const;
  double GetStoredArrayMaxError(int i) const;
  double GetStoredArrayBytes(int i) const;
  const char* GetStoredArraysReport() const;
  ///@}

protected:
  vtkSTMWriter();
  ~vtkSTMWriter() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  vtkTypeBool ProcessRequest(vtkInformation* request, vtkInformationVector** inputVector,
    vtkInformationVector* outputVector) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  /// One time step of `input` into the encoder (the whole mesh: under MPI, rank 0
  /// with every rank's piece merged).
  int WriteStep(vtkPointSet* input);
  /// The arrays of `input` to store at this step, checked against step 0's; false
  /// with a message naming every array that cannot be stored and what to do.
  bool CollectArrays(vtkPointSet* input, double time, std::string& why);
  /// Finishes the file after the last step; Write()'s outcome.
  int FinishWrite(size_t numSteps);
  /// A partitioned write, after the first pass: the ranks agree on the arrays, the
  /// reference extent, the arrays' ranges and which arrays are static; false (on
  /// every rank) with a reason when the pieces cannot be one dataset.
  bool ShareFirstPass(std::string& why);
  /// A partitioned write, after the last step: every rank finishes its part, rank 0
  /// writes the index when every part is complete, the figures are combined;
  /// Write()'s outcome, the same on every rank.
  int FinishParts(size_t numSteps);
  void WriteData() override {} // RequestData does the work, one time step per pass

  char* FileName = nullptr;
  int Codec;
  int Mode;
  double TargetKG;
  double TargetMotion;
  double TargetSTED;
  double TargetNormal;
  double TargetNormalP95;
  int Reorder;
  double MaxError;
  double MaxErrorRel;
  double ReferenceExtent;
  double Omega;
  int QuantBits;
  int BlockFrames;
  int Groups;
  int GammaMax;
  vtkTypeBool WriteAllTimeSteps = 1;
  vtkTypeBool AcceptMissedTarget = 0;
  vtkTypeBool DropArrays = 0;
  char* DropArrayNames = nullptr;
  double ArrayErrorRel = 0;
  double ArrayRmsRel = 0;
  char* ArrayBounds = nullptr;
  char* ArrayRmsTargets = nullptr;
  vtkTypeBool ArrayRangeOfAllSteps = 0;
  vtkTypeBool DetectStaticArrays = 0;
  vtkIdType FramesWritten = 0;
  double LastKGPercent;
  double LastMaxError;
  double LastMotionPercent;
  int LastMissedTargets = 0;
  int LastWriteOK = -1;

private:
  /// Write()'s work; Write() records its outcome.
  int WriteAll();
  /// Reports an error as vtkErrorMacro does and keeps it for LastWriteError.
  void ReportError(const std::string& message);

  vtkSTMWriter(const vtkSTMWriter&) = delete;
  void operator=(const vtkSTMWriter&) = delete;

  struct Internals;
  Internals* Internal;
};

#endif
