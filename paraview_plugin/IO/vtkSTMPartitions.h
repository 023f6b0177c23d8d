// vtkSTMPartitions: the reading side of a partitioned dataset, a `.pstm` index over
// `.stm` parts (docs/format.md, "Partitioned datasets").  Private to the IOSTM module:
// vtkSTMReader holds one vtkSTMPartitionedData when its file is an index and hands it
// every request; the single-file path never comes here.
//
//  - stm_parts::ParseIndex reads and checks the index (first record, version, part
//    count, part records, relative paths);
//  - stm_parts::Assign maps a piece request to parts (a contiguous run of parts
//    balanced by the index's cell counts when parts >= pieces, else one part split
//    among the pieces mapped to it);
//  - vtkSTMPartitionedData opens only the parts of the request, one vtkSTMReader per
//    part (which splits its part in sub-pieces as a single file is split), checks
//    each against its record and part 0, and merges their outputs by global point id.
#ifndef vtkSTMPartitions_h
#define vtkSTMPartitions_h

#include "vtkSmartPointer.h"
#include "vtkType.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

class vtkCellArray;
class vtkDataArraySelection;
class vtkIdList;
class vtkIdTypeArray;
class vtkSTMReader;
class vtkUnsignedCharArray;
class vtkUnstructuredGrid;
struct stm_decoder;

namespace stm_parts
{
/// The point array that carries a part's global point ids (static int64).
extern const char* const GlobalIdsName;

struct PartRecord
{
  uint64_t Points = 0, Cells = 0;
  std::string Path; // as the index writes it, relative to the index's directory
};

struct Index
{
  std::string File, Directory;
  int Version = 0;
  std::vector<PartRecord> Parts;
  std::string PathOf(size_t part) const; // the part's file, joined to Directory
};

/// Reads the index `path`.  false and `why` (naming the line) when it cannot be used.
bool ParseIndex(const std::string& path, Index& index, std::string& why);

/// The parts of piece `piece` of `pieces`: First, Count; SubPiece of SubPieces within
/// the part when several pieces share one part (Count is then 1).
struct Assignment
{
  int First = 0, Count = 0, SubPiece = 0, SubPieces = 1;
};
Assignment Assign(const Index& index, int pieces, int piece);

/// "association name dtype components" of every array of an open decoder, one a line:
/// two parts have the same arrays when these are equal.
std::string ArraySignature(stm_decoder* decoder);
}

class vtkSTMPartitionedData
{
public:
  vtkSTMPartitionedData();
  ~vtkSTMPartitionedData();
  vtkSTMPartitionedData(const vtkSTMPartitionedData&) = delete;
  void operator=(const vtkSTMPartitionedData&) = delete;

  /// Parses the index and probes part 0 (header, times, arrays; no cells, no segment).
  bool Open(const char* indexPath, std::string& why);
  const stm_parts::Index& GetIndex() const { return this->Idx; }
  const std::vector<double>& GetTimes() const { return this->Times; }
  /// The user's arrays of part 0 (stm_global_point_ids left out).
  const std::vector<std::string>& GetPointArrayNames() const { return this->PointNames; }
  const std::vector<std::string>& GetCellArrayNames() const { return this->CellNames; }
  bool HasGlobalIds() const { return this->GlobalIds; }
  uint64_t GetTotalPoints() const;

  /// The piece `piece` of `pieces` at frame time `time` into `output`.  Warnings (for
  /// example: no ghost cells across parts) are appended to `warnings`.
  bool Read(double time, int pieces, int piece, int ghosts, vtkDataArraySelection* pointSel,
    vtkDataArraySelection* cellSel, int threads, vtkUnstructuredGrid* output, std::string& why,
    std::vector<std::string>& warnings);

  /// Decoder groups decoded and skipped over the open parts.
  void GroupCounts(vtkIdType& decoded, vtkIdType& skipped) const;

private:
  bool OpenPart(int part, std::string& why);
  bool LowerPartIds(int first, const std::vector<vtkIdType>& mine, std::vector<char>& dup,
    std::string& why);

  stm_parts::Index Idx;
  std::vector<double> Times;
  std::string Signature; // part 0's ArraySignature
  std::vector<std::string> PointNames, CellNames;
  bool GlobalIds = false;
  std::vector<vtkSmartPointer<vtkSTMReader>> Readers; // per part, null until opened
  std::vector<std::array<int, 3>> LastRequest;        // per part: sub-piece, of, ghosts
  // The duplicate flags from lower parts, kept for one request (pieces, piece, ghosts).
  int DupPieces = 0, DupPiece = -1, DupGhosts = -1;
  std::vector<vtkIdType> DupIds; // sorted global ids that a lower part holds too
  std::array<int, 3> WarnedGhosts = { { 0, -1, -1 } }; // the request last warned about
  // The merge's structure for one request, reused at every time step while the parts
  // give the same cells (their readers share their cells between steps): which copy
  // of each point is kept (per source part, its points' output and local ids), the
  // merged cells, the global ids and the ghost flags.  A time step then only gathers
  // points and arrays.
  struct MergeCache
  {
    std::array<int, 3> Key = { { 0, -1, -1 } };
    std::vector<int> Parts;
    std::vector<vtkSmartPointer<vtkCellArray>> CellsOf; // held: compared by identity
    std::vector<vtkIdType> PointsOf, CellsCount;
    std::vector<vtkSmartPointer<vtkIdList>> Dst, Src; // kept points: output id, local id
    vtkIdType NumPoints = 0;
    int PointType = 0;
    vtkSmartPointer<vtkCellArray> Cells;
    vtkSmartPointer<vtkUnsignedCharArray> Types, CellGhosts, PointGhosts;
    vtkSmartPointer<vtkIdTypeArray> CellIds, PointIds;
  } Merge;
};

#endif
