params = Parameters()
params.add('base_radius', 15.0, min=8.0, max=30.0, semantic_type='base_radius')
params.add('circle_segments', 32, min=16, max=64, semantic_type='profile_segment_count')
params.add('loft_height', 40.0, min=20.0, max=80.0, semantic_type='overall_height')
params.add('top_length', 20.0, min=10.0, max=40.0, semantic_type='top_length')
params.add('top_width', 14.0, min=7.0, max=28.0, expression='top_length * 0.7', semantic_type='top_width')

part = Part('sample_0000102', category='lofted_transition', parameters=params, seed=102, sample_id='sample_0000102', units='mm')
sketch = part.sketch_circle(name='base_profile', radius=params['base_radius'], segments=params['circle_segments'], semantic_type='base_profile')
sketch_2 = part.sketch_rectangle(name='top_profile', width=params['top_length'], height=params['top_width'], semantic_type='top_profile')
moved = part.translate(name='top_lift', target=sketch_2, offset=[0.0, 0.0, params['loft_height']], semantic_type='profile_offset')
loft = part.loft(name='transition', profiles=[sketch, moved], semantic_type='transition_body')

__all__ = ['part']
