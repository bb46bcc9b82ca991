params = Parameters()
params.add('knob_clip', 16.0, min=10.0, max=24.0, semantic_type='clip_size')
params.add('knob_offset', 1.0, min=0.5, max=2.0, semantic_type='offset_distance')
params.add('knob_radius', 10.0, min=6.0, max=15.0, semantic_type='sphere_radius')
params.add('tube_height', 20.0, min=10.0, max=40.0, semantic_type='path_height')
params.add('tube_length', 60.0, min=40.0, max=120.0, semantic_type='path_length')
params.add('tube_mid_length', 30.0, min=20.0, max=60.0, expression='tube_length * 0.5', semantic_type='path_mid_length')
params.add('tube_offset', 10.0, min=5.0, max=20.0, semantic_type='path_offset')
params.add('tube_radius', 3.0, min=1.5, max=5.0, semantic_type='tube_radius')
params.add('tube_segments', 16, min=8, max=32, semantic_type='profile_segment_count')

part = Part('sample_0000112', category='tube_knob', parameters=params, seed=112, sample_id='sample_0000112', units='mm')
tube = part.sweep_tube(name='bent_tube', radius=params['tube_radius'], path_length=params['tube_length'], path_mid_length=params['tube_mid_length'], path_offset=params['tube_offset'], path_height=params['tube_height'], profile_segments=params['tube_segments'], semantic_type='tube_body')
stock = part.clipped_offset_stock(name='end_knob', sphere_radius=params['knob_radius'], clip_size=params['knob_clip'], offset_distance=params['knob_offset'], semantic_type='knob')
join = part.boolean_join(name='tube_with_knob', target=tube, tool=stock, semantic_type='tube_union')

__all__ = ['part']
