(function(){
  'use strict';
  var cards = Array.prototype.slice.call(document.querySelectorAll('article.card'));
  var main = document.querySelector('main'), form = document.getElementById('filters');
  var count = document.getElementById('count'), order = 'report';
  // the sort keys, read once (a dataset read per comparison is slow on 10,000 cards)
  var keyed = cards.map(function(c, i){
    return {card: c, report: i, name: c.dataset.name, wall: -Number(c.dataset.wall), rss: -Number(c.dataset.rss)};
  });
  function sortCards(key){
    var sorted = keyed.slice().sort(function(a, b){
      return a[key] < b[key] ? -1 : a[key] > b[key] ? 1 : a.report - b.report; });
    var frag = document.createDocumentFragment();
    sorted.forEach(function(k){ frag.appendChild(k.card); });
    main.appendChild(frag);
    order = key;
  }
  function apply(){
    var show = form.show.value, step = form.step.value, q = form.q.value.toLowerCase().trim(), n = 0;
    var stepKey = ' ' + step + ' ';
    for (var i = 0; i < cards.length; i++) {
      var d = cards[i].dataset;
      var ok = (show === 'all' || (show === 'failed' && d.failed === '1') || (show === 'warnings' && d.warned === '1'))
        && (step === '' || d.steps.indexOf(stepKey) >= 0) && (q === '' || d.search.indexOf(q) >= 0);
      if (cards[i].hidden === ok) cards[i].hidden = !ok;
      if (ok) n++;
    }
    if (form.sort.value !== order) sortCards(form.sort.value);
    count.textContent = n + ' of ' + cards.length + ' shown';
  }
  form.addEventListener('input', apply);
  form.addEventListener('change', apply);
  form.hidden = false;
  apply();

  // the 3D view: one at a time, its module loaded on the first click
  var dialog = document.getElementById('viewer'), status = document.getElementById('viewer-status');
  var viewer = null;
  function openView(button){
    document.getElementById('viewer-name').textContent = button.dataset.name;
    status.textContent = 'loading ' + button.dataset.glb + ' ...';
    dialog.dataset.state = 'loading';
    if (!dialog.open) dialog.showModal();
    import('./bumpkit-viewer/viewer.js').then(function(m){
      if (viewer) viewer.dispose();
      viewer = m.createViewer(document.getElementById('viewer-canvas'), dialog.querySelector('form'));
      return viewer.load(button.dataset.glb);
    }).then(function(info){
      status.textContent = info;
      dialog.dataset.state = 'ready';
    }, function(err){
      status.textContent = (location.protocol === 'file:'
        ? 'The 3D view needs the page served over HTTP (browsers load modules only from a server): run '
          + '"python3 -m http.server" in the folder above the page and the outputs, and open the page from it. '
        : '') + 'Could not show ' + button.dataset.glb + ': ' + err;
      dialog.dataset.state = 'error';
    });
  }
  dialog.addEventListener('close', function(){ if (viewer) { viewer.dispose(); viewer = null; } });
  Array.prototype.forEach.call(document.querySelectorAll('button.view3d'), function(b){
    b.hidden = false;
    b.addEventListener('click', function(){ openView(b); });
  });
})();
