params = Parameters()
params.add('block_height', 25.0, min=12.0, max=50.0, semantic_type='overall_height')
params.add('block_size', 40.0, min=24.0, max=80.0, semantic_type='overall_size')
params.add('recess_depth', 3.0, min=1.0, max=6.0, semantic_type='recess_depth')
params.add('recess_offset', 10.0, min=6.0, max=20.0, expression='block_size * 0.25', semantic_type='recess_offset')
params.add('recess_radius', 5.0, min=2.0, max=6.0, semantic_type='recess_radius')
params.add('thread_depth', 15.0, min=7.2, max=30.0, expression='block_height * 0.6', semantic_type='thread_depth')
params.add('thread_diameter', 8.0, min=4.0, max=12.0, semantic_type='thread_major_diameter')
params.add('thread_pitch', 1.25, min=0.5, max=2.0, semantic_type='thread_pitch')

part = Part('sample_0000106', category='threaded_block', parameters=params, seed=106, sample_id='sample_0000106', units='mm')
box = part.box(name='block', length=params['block_size'], width=params['block_size'], height=params['block_height'], semantic_type='main_body')
thread = part.threaded_hole_on_face(name='center_thread', target=box.top_face(), major_diameter=params['thread_diameter'], pitch=params['thread_pitch'], depth=params['thread_depth'], offset=[0.0, 0.0], offset_mode='face', direction='inward', semantic_type='threaded_hole')
sketch = part.sketch_circle(name='recess_outline', radius=params['recess_radius'], segments=32, semantic_type='recess_profile')
profile_cut = part.profile_cut_on_face(name='corner_recess', target=thread.top_face(), profile=sketch, depth=params['recess_depth'], offset=[params['recess_offset'], params['recess_offset']], offset_mode='face', direction='inward', semantic_type='recess')

__all__ = ['part']
