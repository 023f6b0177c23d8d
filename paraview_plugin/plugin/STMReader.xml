<ServerManagerConfiguration>
  <!-- libstm (.stm) deforming mesh animations: a reader and a writer (issue #5). -->
  <ProxyGroup name="sources">
    <SourceProxy name="STMReader" class="vtkSTMReader" label="STM Reader">
      <Documentation short_help="Reads libstm (.stm) deforming mesh animations.">
        Reads a .stm file written by libstm: fixed cells, one frame of point positions
        per time step.  Point array stm_group holds each vertex's group in the current
        temporal segment; field data stm_segment, stm_segment_case, stm_num_groups and
        stm_frame describe the segment.  The points are double when the file records
        float64 input, float otherwise (field data STM_input_precision, 64 or 32).  Field
        data STM_KG_percent, STM_max_error, STM_motion_percent, STM_STED and STM_missed_targets
        (bits: 1 KG, 2 motion, 4 error bound, 8 STED; 0 = every promise kept) give what
        the encoder recorded for the whole file, STM_segment_* the same for the current
        segment (files of format 1.2; STM_stats_recorded is 0 for older ones).  The
        file's point and cell arrays (format 1.3) are offered in PointArrayStatus and
        CellArrayStatus, with their names, dtypes and components; field data
        STM_point_NAME_bound / _max_error / _bytes (and STM_cell_...) give each read
        array's bound (0 = exact), largest recorded error and coded bytes.  A file
        cut short shows its complete frames.
      </Documentation>
      <StringVectorProperty name="FileName" animateable="0" command="SetFileName"
                            number_of_elements="1" panel_visibility="never">
        <FileListDomain name="files"/>
        <Documentation>The .stm file to read.</Documentation>
      </StringVectorProperty>
      <StringVectorProperty name="PointArrayInfo" information_only="1">
        <ArraySelectionInformationHelper attribute_name="Point"/>
      </StringVectorProperty>
      <StringVectorProperty name="PointArrayStatus" command="SetPointArrayStatus"
                            number_of_elements="0" repeat_command="1"
                            number_of_elements_per_command="2" element_types="2 0"
                            information_property="PointArrayInfo">
        <ArraySelectionDomain name="array_list">
          <RequiredProperties>
            <Property name="PointArrayInfo" function="ArrayList"/>
          </RequiredProperties>
        </ArraySelectionDomain>
        <Documentation>The point arrays of the file to read (all by default); only the
        selected ones are decoded.  Names, dtypes and components are the file's.</Documentation>
      </StringVectorProperty>
      <StringVectorProperty name="CellArrayInfo" information_only="1">
        <ArraySelectionInformationHelper attribute_name="Cell"/>
      </StringVectorProperty>
      <StringVectorProperty name="CellArrayStatus" command="SetCellArrayStatus"
                            number_of_elements="0" repeat_command="1"
                            number_of_elements_per_command="2" element_types="2 0"
                            information_property="CellArrayInfo">
        <ArraySelectionDomain name="array_list">
          <RequiredProperties>
            <Property name="CellArrayInfo" function="ArrayList"/>
          </RequiredProperties>
        </ArraySelectionDomain>
        <Documentation>The cell arrays of the file to read (all by default); only the
        selected ones are decoded.</Documentation>
      </StringVectorProperty>
      <DoubleVectorProperty name="TimestepValues" information_only="1" repeatable="1">
        <TimeStepsInformationHelper/>
        <Documentation>The times of the file's frames.</Documentation>
      </DoubleVectorProperty>
      <IdTypeVectorProperty name="DecodedGroups" command="GetDecodedGroups"
                            information_only="1">
        <SimpleIdTypeInformationHelper/>
        <Documentation>Vertex groups this process's decoder has decoded since the file
        was opened (a piece decodes only the groups of its points).</Documentation>
      </IdTypeVectorProperty>
      <IdTypeVectorProperty name="SkippedGroups" command="GetSkippedGroups"
                            information_only="1">
        <SimpleIdTypeInformationHelper/>
        <Documentation>Vertex groups this process's decoder has skipped since the file
        was opened: those holding none of its piece's points.</Documentation>
      </IdTypeVectorProperty>
      <IntVectorProperty name="DecoderThreads" command="SetDecoderThreads"
                         number_of_elements="1" default_values="1"
                         panel_visibility="advanced">
        <IntRangeDomain name="range" min="1" max="256"/>
        <Documentation>Worker threads of the decoder: a segment's vertex groups decode
        in parallel, and a time step of a mesh of 32768 vertices or more is
        reconstructed on several threads. The points are the same bit for bit.
        Default 1.</Documentation>
      </IntVectorProperty>
      <Hints>
        <ReaderFactory extensions="stm pstm" file_description="libstm Animation Files"/>
      </Hints>
    </SourceProxy>
  </ProxyGroup>

  <ProxyGroup name="writers">
    <WriterProxy name="STMWriter" class="vtkSTMWriter" label="STM Writer"
                 supports_parallel="1">
      <Documentation short_help="Writes every time step as a libstm (.stm) animation.">
        Writes a temporal unstructured grid or polydata whose cells do not change as a
        .stm file (all time steps), compressed by libstm.  By default the trajectory
        codec writes a file that looks like the original (every segment with STED at
        most 0.01 and vertex normals within 1 degree on average, 3 at the 95th
        percentile, KG at most 0.5 %: libstm's visual default); TargetKG, TargetSTED,
        MaxError or MaxErrorRel (of a bounding-box diagonal) replace it; the paper
        codecs use Omega.  Every
        point and cell array is stored too, exactly (or float arrays within
        ArrayErrorRel of their range); DropArrayNames and DropArrays leave arrays out.
      </Documentation>
      <InputProperty name="Input" command="SetInputConnection">
        <ProxyGroupDomain name="groups">
          <Group name="sources"/>
          <Group name="filters"/>
        </ProxyGroupDomain>
        <DataTypeDomain name="input_type" composite_data_supported="0">
          <DataType value="vtkPointSet"/>
        </DataTypeDomain>
      </InputProperty>
      <StringVectorProperty name="FileName" command="SetFileName" number_of_elements="1">
        <Documentation>The .stm file to write.</Documentation>
      </StringVectorProperty>
      <IntVectorProperty name="Codec" command="SetCodec" number_of_elements="1"
                         default_values="3">
        <EnumerationDomain name="enum">
          <!-- The values are stm.h's stm_codec ids; each text begins with its
               stm_codec_name (test_vtkSTMReader.cxx checks both). -->
          <Entry value="3" text="trajectory codec (default)"/>
          <Entry value="1" text="paper: float32 PCA"/>
          <Entry value="2" text="quantized PCA"/>
        </EnumerationDomain>
        <Documentation>Payload codec (stm --codec): the trajectory codec (trajectory PCA,
        spatial prediction, range coding; its error is set by TargetKG, TargetSTED,
        MaxError or MaxErrorRel), the paper's PCA storage (float32 + zlib; error set by
        Omega, quantized when QuantBits is above 0) or the uniformly quantized PCA
        (QuantBits bits, 16 when QuantBits is 0).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Mode" command="SetMode" number_of_elements="1" default_values="2">
        <EnumerationDomain name="enum">
          <!-- stm.h's stm_mode ids; each text begins with its stm_mode_name. -->
          <Entry value="2" text="Long blocks"/>
          <Entry value="1" text="Adaptive segmentation"/>
          <Entry value="0" text="Fixed blocks"/>
        </EnumerationDomain>
        <Documentation>Long fixed blocks with one vertex group (the default, what the
        trajectory codec compresses best), the paper's adaptive spatio-temporal segmentation,
        or fixed temporal blocks of BlockFrames frames with one vertex group
        (stm --mode long|adaptive|fixed).</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="TargetKG" command="SetTargetKG" number_of_elements="1"
                            default_values="0">
        <DoubleRangeDomain name="range" min="0" max="100"/>
        <Documentation>trajectory codec: target KG error in percent (stm --target-kg); each
        segment is coded with the coarsest step that meets it.  Used when TargetSTED,
        MaxError and MaxErrorRel are 0.  0 (the default) = the visual default (STED 0.01,
        vertex normals 1 degree mean and 3 at the 95th percentile, KG 0.5 %); 0.5 is
        the default of libstm 0.5.0, smaller files with visibly rough shading.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="TargetMotion" command="SetTargetMotion" number_of_elements="1"
                            default_values="5" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" max="100"/>
        <Documentation>trajectory codec with TargetKG or the visual default: motion target in percent
        (libstm parameter target_motion): the RMS error of the displacement from the
        first time step stays within this fraction of the RMS displacement, so that a
        series that barely moves keeps its motion.  0 = off.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="TargetSTED" command="SetTargetSTED" number_of_elements="1"
                            default_values="0" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" max="10"/>
        <Documentation>trajectory codec: target STED of every segment, a fraction
        (stm --target-sted); 0 = off.  Takes precedence over TargetKG.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="TargetNormal" command="SetTargetNormal" number_of_elements="1"
                            default_values="0" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" max="180"/>
        <Documentation>trajectory codec: mean vertex-normal error of every segment in
        degrees (stm --target-normal), checked beside TargetKG or TargetSTED or in place
        of the visual default's 1 degree; 0 = the visual default's, or off beside a
        target.  Refused with MaxError or MaxErrorRel.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="TargetNormalP95" command="SetTargetNormalP95"
                            number_of_elements="1" default_values="0" panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0" max="180"/>
        <Documentation>trajectory codec: the same for the 95th percentile of the
        vertex-normal error (stm --target-normal-p95; the visual default's is 3).</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="Reorder" command="SetReorder" number_of_elements="1"
                         default_values="0" panel_visibility="advanced">
        <EnumerationDomain name="enum">
          <Entry value="0" text="keep the order"/>
          <Entry value="1" text="reorder for the smallest connectivity"/>
          <Entry value="2" text="reorder, keep the input ids as arrays"/>
        </EnumerationDomain>
        <Documentation>Let the file reorder the points and cells for the smallest
        connectivity (stm --reorder): a mesh of triangles then costs about 2 bits per
        triangle instead of 9-25. The file is read back in its own order; 2 also
        stores the input ids as the arrays stm_original_point_ids and
        stm_original_cell_ids. Default 0 (keep the order).</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="MaxError" command="SetMaxError" number_of_elements="1"
                            default_values="0">
        <DoubleRangeDomain name="range" min="0"/>
        <Documentation>trajectory codec: error bound in the units of the coordinates
        (stm --max-error): every decoded coordinate of every time step is within MaxError
        of the input.  0 = off.  Wins over MaxErrorRel and the targets.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="MaxErrorRel" command="SetMaxErrorRel" number_of_elements="1"
                            default_values="0">
        <DoubleRangeDomain name="range" min="0" max="1"/>
        <Documentation>trajectory codec: the same bound as a fraction of a length: every
        decoded coordinate is within MaxErrorRel times ReferenceExtent, or, when that is
        0, times the bounding-box diagonal of the first time step (the writer streams
        the time steps, so it does not know the later ones in advance).  0 = off.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="ReferenceExtent" command="SetReferenceExtent"
                            number_of_elements="1" default_values="0"
                            panel_visibility="advanced">
        <DoubleRangeDomain name="range" min="0"/>
        <Documentation>trajectory codec: the length MaxErrorRel is a fraction of, in the
        units of the points, typically the diagonal of the whole series' bounding box
        (pvd2stm gives it); 0 = the first time step's diagonal.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="Omega" command="SetOmega" number_of_elements="1"
                            default_values="0.99">
        <DoubleRangeDomain name="range" min="0.5" max="1.0"/>
        <Documentation>Paper codecs (Codec 1 and 2) only: information persistence rate of
        each PCA (stm --omega); with omega w, the KG error stays near or below
        100*sqrt(1-w) percent.  Ignored by the trajectory codec.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="QuantBits" command="SetQuantBits" number_of_elements="1"
                         default_values="0">
        <IntRangeDomain name="range" min="0" max="24"/>
        <Documentation>Paper codecs (Codec 1 and 2) only: 0 = float32 payload; 8..24 =
        uniform quantization bits (stm --quant-bits).  Ignored by the trajectory
        codec.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="BlockFrames" command="SetBlockFrames" number_of_elements="1"
                         default_values="25" panel_visibility="advanced">
        <IntRangeDomain name="range" min="1" max="1000"/>
        <Documentation>Frames per block in fixed mode (Mode 0, stm --block).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="Groups" command="SetGroups" number_of_elements="1"
                         default_values="4" panel_visibility="advanced">
        <IntRangeDomain name="range" min="1" max="64"/>
        <Documentation>Maximal number of vertex groups N_g (stm --groups).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="GammaMax" command="SetGammaMax" number_of_elements="1"
                         default_values="50" panel_visibility="advanced">
        <IntRangeDomain name="range" min="2" max="1000"/>
        <Documentation>Longest temporal segment gamma_max (stm --gamma-max).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="AcceptMissedTarget" command="SetAcceptMissedTarget"
                         number_of_elements="1" default_values="0" panel_visibility="advanced">
        <BooleanDomain name="bool"/>
        <Documentation>Off (default): a file that misses its KG or motion target or its
        error bound (STM_WARNING_TARGET_MISSED) is reported as an error, with what was
        missed (the complete file is kept).  On: reported as a warning.</Documentation>
      </IntVectorProperty>
      <DoubleVectorProperty name="ArrayErrorRel" command="SetArrayErrorRel"
                            number_of_elements="1" default_values="0">
        <DoubleRangeDomain name="range" min="0" max="1"/>
        <Documentation>Point and cell arrays of float or double values: 0 (default) =
        stored exactly, bit for bit; above 0 = every decoded value within ArrayErrorRel
        times the array's range (largest minus smallest value) in the first time step
        written (the writer streams the time steps, so it does not know the later
        ones' range; ArrayRangeOfAllSteps takes the whole series' range instead).
        Integer arrays are always stored exactly.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="ArrayRmsRel" command="SetArrayRmsRel"
                            number_of_elements="1" default_values="0">
        <DoubleRangeDomain name="range" min="0" max="1"/>
        <Documentation>Point and cell arrays of float or double values: 0 (default) = no
        target; above 0 = a target RMS error of ArrayRmsRel times the array's range (as
        for ArrayErrorRel) on every segment, libstm choosing the coarsest grid that
        meets it (pvd2stm's --array-rms-rel).  With ArrayErrorRel or ArrayBounds both
        hold; an array that ArrayBounds stores exactly (NAME=0) stays
        exact.</Documentation>
      </DoubleVectorProperty>
      <StringVectorProperty name="ArrayBounds" command="SetArrayBounds"
                            number_of_elements="1" default_values="">
        <Documentation>Per-array relative bounds that override ArrayErrorRel,
        "NAME=REL,NAME=REL" (REL in [0, 1], 0 = exact; pvd2stm's --array-bound).  Naming
        an array that is not stored, or an integer array, fails the write.</Documentation>
      </StringVectorProperty>
      <StringVectorProperty name="ArrayRmsTargets" command="SetArrayRmsTargets"
                            number_of_elements="1" default_values="">
        <Documentation>Per-array RMS targets that override ArrayRmsRel,
        "NAME=REL,NAME=REL" (REL in [0, 1], 0 = no target for that array; pvd2stm's
        --array-rms).  Naming an array that is not stored, or an integer array, fails
        the write.</Documentation>
      </StringVectorProperty>
      <IntVectorProperty name="ArrayRangeOfAllSteps" command="SetArrayRangeOfAllSteps"
                         number_of_elements="1" default_values="0" panel_visibility="advanced">
        <BooleanDomain name="bool"/>
        <Documentation>Off (default): ArrayErrorRel, ArrayBounds and ArrayRmsRel are relative to each
        array's range in the first time step.  On: every time step is read once first
        to measure each float array's range over the whole series, and the bounds are
        relative to that (as pvd2stm's); the input is read twice.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="DetectStaticArrays" command="SetDetectStaticArrays"
                         number_of_elements="1" default_values="0" panel_visibility="advanced">
        <BooleanDomain name="bool"/>
        <Documentation>On: every time step is read once first, and an array whose values
        are the same at every step (material ids, a rest shape) is stored once, as a
        static array; the input is read twice.  Off (default): every array is stored at
        every step.</Documentation>
      </IntVectorProperty>
      <StringVectorProperty name="DropArrayNames" command="SetDropArrayNames"
                            number_of_elements="1" default_values="">
        <Documentation>Comma-separated names of point or cell arrays to leave out (a
        warning names them); a name the first time step does not have fails the
        write.  Every other array is stored.</Documentation>
      </StringVectorProperty>
      <IntVectorProperty name="DropArrays" command="SetDropArrays"
                         number_of_elements="1" default_values="0">
        <BooleanDomain name="bool"/>
        <Documentation>Off (default): every point and cell array is stored, and an array
        that cannot be (strings, bits, more than 9 components, missing in a later time
        step, changing its type or components) fails the write with its name; nothing
        is dropped in silence.  On: no array is stored, with a warning naming
        them.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="WriteAllTimeSteps" command="SetWriteAllTimeSteps"
                         number_of_elements="1" default_values="1">
        <BooleanDomain name="bool"/>
        <Documentation>Write every time step (default) or only the current one.</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="LastWriteOK" command="GetLastWriteOK" information_only="1">
        <SimpleIntInformationHelper/>
        <Documentation>1 when the last write succeeded, 0 when it failed (its file is
        not there, or is complete but misses a promise: see LastWriteError), -1 before
        any. paraview.simple.SaveData ignores a writer's failure; a script that must
        know creates the writer (CreateWriter), calls UpdatePipeline() and
        UpdatePropertyInformation(), and reads this.</Documentation>
      </IntVectorProperty>
      <StringVectorProperty name="LastWriteError" command="GetLastWriteError"
                            information_only="1">
        <SimpleStringInformationHelper/>
        <Documentation>The errors of the last write, one per line; empty when it
        succeeded.</Documentation>
      </StringVectorProperty>
      <IdTypeVectorProperty name="FramesWritten" command="GetFramesWritten"
                            information_only="1">
        <SimpleIdTypeInformationHelper/>
        <Documentation>Frames written by the last successful write.</Documentation>
      </IdTypeVectorProperty>
      <DoubleVectorProperty name="LastKGPercent" command="GetLastKGPercent"
                            information_only="1">
        <SimpleDoubleInformationHelper/>
        <Documentation>KG error (percent) of the last file written.</Documentation>
      </DoubleVectorProperty>
      <DoubleVectorProperty name="LastMaxError" command="GetLastMaxError"
                            information_only="1">
        <SimpleDoubleInformationHelper/>
        <Documentation>Largest coordinate error of the last file written.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="LastMissedTargets" command="GetLastMissedTargets"
                         information_only="1">
        <SimpleIntInformationHelper/>
        <Documentation>The promises the last file misses (STM_MISSED_* bits: 1 KG, 2
        motion, 4 error bound, 8 STED); 0 when it keeps every one.</Documentation>
      </IntVectorProperty>
      <StringVectorProperty name="StoredArraysReport" command="GetStoredArraysReport"
                            information_only="1">
        <SimpleStringInformationHelper/>
        <Documentation>One line per point or cell array the last file stores: its
        name, bound, largest error and bytes.</Documentation>
      </StringVectorProperty>
      <Hints>
        <Property name="Input" show="0"/>
        <Property name="FileName" show="0"/>
        <WriterFactory extensions="stm pstm" file_description="libstm Animation Files"/>
      </Hints>
    </WriterProxy>
  </ProxyGroup>
</ServerManagerConfiguration>
