params = Parameters()
params.add('adapter_height', 30.0, min=15.0, max=60.0, semantic_type='overall_height')
params.add('adapter_lower_radius', 18.0, min=12.0, max=30.0, semantic_type='lower_radius')
params.add('adapter_segments', 48, min=24, max=96, semantic_type='profile_segment_count')
params.add('adapter_upper_radius', 10.0, min=6.0, max=12.0, semantic_type='upper_radius')
params.add('bushing_inner_radius', 4.0, min=2.0, max=5.0, semantic_type='bore_radius')
params.add('bushing_outer_radius', 10.0, min=6.0, max=12.0, expression='adapter_upper_radius', semantic_type='outer_radius')
params.add('bushing_section_height', 12.0, min=5.0, max=25.0, semantic_type='bushing_height')

part = Part('sample_0000111', category='turned_adapter', parameters=params, seed=111, sample_id='sample_0000111', units='mm')
adapter = part.loft_adapter(name='reducer', lower_radius=params['adapter_lower_radius'], upper_radius=params['adapter_upper_radius'], height=params['adapter_height'], segments=params['adapter_segments'], semantic_type='reducer_body')
bushing = part.revolved_bushing(name='sleeve', inner_radius=params['bushing_inner_radius'], outer_radius=params['bushing_outer_radius'], section_height=params['bushing_section_height'], semantic_type='sleeve')
moved = part.translate(name='sleeve_place', target=bushing, offset=[0.0, 0.0, params['adapter_height']], semantic_type='sleeve_placement')
join = part.boolean_join(name='adapter_with_sleeve', target=adapter, tool=moved, semantic_type='adapter_union')

__all__ = ['part']
