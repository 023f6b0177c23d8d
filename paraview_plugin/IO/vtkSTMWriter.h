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
 * The codec parameters mirror stm.h's STM_PARAM_*: Omega, Mode, QuantBits,
 * BlockFrames, Groups, GammaMax.  Defaults are libstm's.
 */
#ifndef vtkSTMWriter_h
#define vtkSTMWriter_h

#include "vtkIOSTMModule.h" // For export macro
#include "vtkWriter.h"

class VTKIOSTM_EXPORT vtkSTMWriter : public vtkWriter
{
public:
  static vtkSTMWriter* New();
  vtkTypeMacro(vtkSTMWriter, vtkWriter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The .stm file to write (libstm writes FILE.partial and renames it at the end).
  vtkSetStringMacro(FileName);
  vtkGetStringMacro(FileName);
  ///@}

  ///@{
  /// omega, information persistence rate of each PCA, in (0, 1] (STM_PARAM_OMEGA).
  vtkSetClampMacro(Omega, double, 1e-6, 1.0);
  vtkGetMacro(Omega, double);
  ///@}

  ///@{
  /// 1 = the paper's adaptive segmentation, 0 = fixed blocks (STM_PARAM_MODE).
  vtkSetClampMacro(Mode, int, 0, 1);
  vtkGetMacro(Mode, int);
  ///@}

  ///@{
  /// 0 = float32 payload, 8..24 = uniform quantization bits (STM_PARAM_QUANT_BITS).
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

  /// Write every time step (or the current one) to FileName; 1 on success, 0 (with
  /// a vtkErrorMacro message, and no file left) on failure.
  int Write() override;

  /// Frames written by the last successful Write().
  vtkGetMacro(FramesWritten, vtkIdType);

protected:
  vtkSTMWriter();
  ~vtkSTMWriter() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  vtkTypeBool ProcessRequest(vtkInformation* request, vtkInformationVector** inputVector,
    vtkInformationVector* outputVector) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  void WriteData() override {} // RequestData does the work, one time step per pass

  char* FileName = nullptr;
  double Omega;
  int Mode;
  int QuantBits;
  int BlockFrames;
  int Groups;
  int GammaMax;
  vtkTypeBool WriteAllTimeSteps = 1;
  vtkIdType FramesWritten = 0;

private:
  vtkSTMWriter(const vtkSTMWriter&) = delete;
  void operator=(const vtkSTMWriter&) = delete;

  struct Internals;
  Internals* Internal;
};

#endif
