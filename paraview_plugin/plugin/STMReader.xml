<ServerManagerConfiguration>
  <!-- libstm (.stm) deforming mesh animations: a reader and a writer (issue #5). -->
  <ProxyGroup name="sources">
    <SourceProxy name="STMReader" class="vtkSTMReader" label="STM Reader">
      <Documentation short_help="Reads libstm (.stm) deforming mesh animations.">
        Reads a .stm file written by libstm: fixed cells, one frame of point positions
        per time step.  Point array stm_group holds each vertex's group in the current
        temporal segment; field data stm_segment, stm_segment_case, stm_num_groups and
        stm_frame describe the segment.  A file cut short shows its complete frames.
      </Documentation>
      <StringVectorProperty name="FileName" animateable="0" command="SetFileName"
                            number_of_elements="1" panel_visibility="never">
        <FileListDomain name="files"/>
        <Documentation>The .stm file to read.</Documentation>
      </StringVectorProperty>
      <DoubleVectorProperty name="TimestepValues" information_only="1" repeatable="1">
        <TimeStepsInformationHelper/>
        <Documentation>The times of the file's frames.</Documentation>
      </DoubleVectorProperty>
      <Hints>
        <ReaderFactory extensions="stm" file_description="libstm Animation Files"/>
      </Hints>
    </SourceProxy>
  </ProxyGroup>

  <ProxyGroup name="writers">
    <WriterProxy name="STMWriter" class="vtkSTMWriter" label="STM Writer">
      <Documentation short_help="Writes every time step as a libstm (.stm) animation.">
        Writes a temporal unstructured grid or polydata whose cells do not change as a
        .stm file (all time steps), compressed by libstm with error controlled by Omega.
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
      <DoubleVectorProperty name="Omega" command="SetOmega" number_of_elements="1"
                            default_values="0.99">
        <DoubleRangeDomain name="range" min="0.5" max="1.0"/>
        <Documentation>Information persistence rate of each PCA (stm --omega): with omega w,
        the KG error stays near or below 100*sqrt(1-w) percent.</Documentation>
      </DoubleVectorProperty>
      <IntVectorProperty name="Mode" command="SetMode" number_of_elements="1" default_values="1">
        <EnumerationDomain name="enum">
          <Entry value="1" text="Adaptive segmentation"/>
          <Entry value="0" text="Fixed blocks"/>
        </EnumerationDomain>
        <Documentation>Adaptive spatio-temporal segmentation (the paper) or fixed temporal
        blocks with one vertex group (stm --mode).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="QuantBits" command="SetQuantBits" number_of_elements="1"
                         default_values="0">
        <IntRangeDomain name="range" min="0" max="24"/>
        <Documentation>0 = float32 payload; 8..24 = uniform quantization bits
        (stm --quant-bits).</Documentation>
      </IntVectorProperty>
      <IntVectorProperty name="BlockFrames" command="SetBlockFrames" number_of_elements="1"
                         default_values="25" panel_visibility="advanced">
        <IntRangeDomain name="range" min="1" max="1000"/>
        <Documentation>Frames per block in fixed mode (stm --block).</Documentation>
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
      <IntVectorProperty name="WriteAllTimeSteps" command="SetWriteAllTimeSteps"
                         number_of_elements="1" default_values="1">
        <BooleanDomain name="bool"/>
        <Documentation>Write every time step (default) or only the current one.</Documentation>
      </IntVectorProperty>
      <Hints>
        <Property name="Input" show="0"/>
        <Property name="FileName" show="0"/>
        <WriterFactory extensions="stm" file_description="libstm Animation Files"/>
      </Hints>
    </WriterProxy>
  </ProxyGroup>
</ServerManagerConfiguration>
